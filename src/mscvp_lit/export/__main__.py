"""Fuse a test run's depth maps again: ``python -m mscvp_lit.export --run-dir RUN [--preset fusibile]``.

Writes ``<out>/points/<scan>_<preset>.ply`` (``--out`` defaults to the run folder; overridden settings
join the name, e.g. ``scan24_cvp_conf_threshold0.5.ply``, and an existing cloud is only replaced with
``--overwrite``) and prints one JSON object per scan (with DTU metrics when ``--dtu-gt`` is given; values
that are not finite are ``null``). Scans are read, fused and evaluated by :mod:`mscvp_lit.export`, as in
the test loop. The options that override a setting come from the settings dataclasses
(:func:`mscvp_lit.fusion.presets.setting_flags`).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import torch

from mscvp_lit.export import (
    DTUEvaluator,
    RunLayout,
    ScanFusion,
    fuse_and_evaluate,
    load_run_scan,
    run_scans,
)
from mscvp_lit.export.summary import finite_or_none
from mscvp_lit.fusion.api import fusion_settings
from mscvp_lit.fusion.presets import FUSION_PRESETS, setting_flags


def cloud_name(scan: str, preset: str, overrides: dict[str, object]) -> str:
    """``<scan>_<preset>[_<key><value>...]``: other settings never share a file."""
    return "_".join([scan, preset] + [f"{k}{v}" for k, v in sorted(overrides.items()) if v is not None])


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mscvp_lit.export", description=__doc__.split("\n")[0])
    parser.add_argument(
        "--run-dir", required=True, help="test run output folder (depth/, confidence/, cams/)"
    )
    parser.add_argument("--scans", nargs="*", default=None, help="scans to fuse (default: all in the run)")
    parser.add_argument("--preset", default="cvp", choices=sorted(FUSION_PRESETS), help="method + thresholds")
    flags = setting_flags()
    for name, flag in flags.items():
        parser.add_argument(f"--{name.replace('_', '-')}", type=flag.type, default=None, help=flag.help)
    parser.add_argument("--dtu-gt", default=None, help="DTU evaluation root: also compute acc/comp/overall")
    parser.add_argument("--out", default=None, help="output folder (default: the run folder)")
    parser.add_argument("--overwrite", action="store_true", help="replace a cloud fused before")
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    args = parser.parse_args(argv)
    overrides = {name: getattr(args, name) for name in flags}
    try:
        fusion = ScanFusion(args.preset, fusion_settings(args.preset, **overrides))
        evaluator = DTUEvaluator(Path(args.dtu_gt)) if args.dtu_gt else None
        scans = args.scans or run_scans(args.run_dir)
        out = RunLayout(Path(args.out or args.run_dir))
        plys = {scan: out.points(cloud_name(scan, args.preset, overrides)) for scan in scans}
        existing = [str(p) for p in plys.values() if p.exists()]
        if existing and not args.overwrite:
            raise FileExistsError(
                f"{', '.join(existing)} exist(s) (fused before with these settings): pass --overwrite "
                "to replace, or --out DIR"
            )
        if evaluator is not None:
            evaluator.check(scans)
        for scan in scans:
            views = load_run_scan(args.run_dir, scan)
            metrics = fuse_and_evaluate(views, fusion, evaluator, plys[scan], args.device)
            report = {
                "scan": scan,
                "ply": str(plys[scan]),
                "num_points": metrics.pop("num_points"),
                "num_views": metrics.pop("num_views"),
                **metrics,
            }
            print(json.dumps(finite_or_none(report), allow_nan=False))
    except (OSError, ValueError, KeyError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
