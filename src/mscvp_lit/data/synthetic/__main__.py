"""Command line: ``python -m mscvp_lit.data.synthetic --out DIR --scenes N --layout dtu|blendedmvs``."""

from __future__ import annotations

import argparse
import sys
import time

from .generate import SyntheticParams, generate
from .scene import ARRANGEMENTS, DEFAULT_ARRANGEMENT


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mscvp_lit.data.synthetic", description=__doc__)
    parser.add_argument("--out", required=True, help="output folder (must not exist)")
    parser.add_argument("--scenes", type=int, default=8, help="number of scenes (scan1 .. scanN)")
    parser.add_argument("--layout", choices=["dtu", "blendedmvs", "all"], default="dtu")
    parser.add_argument("--views", type=int, default=10, help="cameras per scene")
    parser.add_argument("--lights", type=int, default=7, help="lights (DTU training layout: 0 .. N-1)")
    parser.add_argument("--height", type=int, default=128)
    parser.add_argument("--width", type=int, default=160)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--arrangement",
        choices=ARRANGEMENTS,
        default=DEFAULT_ARRANGEMENT,
        help="tabletop: primitives on a fixed ground; scattered: random positions, ground, backdrop, texture scales",
    )
    args = parser.parse_args(argv)
    layouts = ("dtu", "blendedmvs") if args.layout == "all" else (args.layout,)
    try:
        params = SyntheticParams(
            args.scenes,
            args.views,
            args.lights,
            args.height,
            args.width,
            args.seed,
            layouts,
            args.arrangement,
        )
        start = time.perf_counter()
        out = generate(args.out, params)
    except (ValueError, FileExistsError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(
        f"wrote {args.scenes} scenes ({', '.join(layouts)}) to {out} in {time.perf_counter() - start:.1f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
