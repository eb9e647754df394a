"""``python -m mscvp_lit.colmap --images DIR --out SCENE``: photos -> MVSNet scene (:mod:`mscvp_lit.colmap.bridge`).

Progress goes to stderr, one JSON summary line to stdout; exit status 2 on bad input or without pycolmap.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence

from mscvp_lit.colmap.bridge import (
    SCENE_ERRORS,
    STAGES_FROM_MODEL,
    STAGES_FROM_PHOTOS,
    build_parser,
    build_scene,
    scene_error_line,
)
from mscvp_lit.colmap.progress import Progress


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    stages = STAGES_FROM_MODEL if args.sparse else STAGES_FROM_PHOTOS
    try:
        summary = build_scene(args, Progress(stages, quiet=args.quiet))
    except SCENE_ERRORS as err:
        print(scene_error_line(err), file=sys.stderr)
        return 2
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
