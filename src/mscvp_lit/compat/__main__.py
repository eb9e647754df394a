"""``python -m mscvp_lit.compat convert OFFICIAL.ckpt OUT.ckpt --variant {cvp_mvsnet,mscvp_mvsnet}``."""

from __future__ import annotations

import argparse
import sys

from mscvp_lit.compat.checkpoint import FAITHFUL_NET_CONFIG, convert_official_checkpoint
from mscvp_lit.compat.keys import VARIANTS


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mscvp_lit.compat", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    convert = sub.add_parser("convert", help="official checkpoint -> Lightning checkpoint (ckpt_path=...)")
    convert.add_argument("source", help="official .ckpt ({'epoch', 'model', 'optimizer'})")
    convert.add_argument("target", help="output Lightning checkpoint")
    convert.add_argument("--variant", required=True, choices=VARIANTS)
    args = parser.parse_args(argv)
    try:
        out = convert_official_checkpoint(args.source, args.target, args.variant)
    except (FileNotFoundError, ValueError, RuntimeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(f"wrote {out}; evaluate with model/net={FAITHFUL_NET_CONFIG[args.variant]} ckpt_path={out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
