"""``python -m mscvp_lit.fusion`` was the re-fuse command; it is ``python -m mscvp_lit.export`` now (the
fusion package does not import the export above it). Says so and exits with status 2."""

from __future__ import annotations

import sys

MOVED = (
    "error: python -m mscvp_lit.fusion has moved: re-fuse a test run with "
    "python -m mscvp_lit.export --run-dir RUN [--preset ...] (the same options)"
)

if __name__ == "__main__":
    print(MOVED, file=sys.stderr)
    raise SystemExit(2)
