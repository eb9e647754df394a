"""Fuse a test run's depth maps again: ``python -m mscvp_lit.export --run-dir RUN [--preset fusibile]``.

Writes ``<out>/points/<scan>_<preset>.ply`` (``--out`` defaults to the run folder; overridden settings
join the name, e.g. ``scan24_cvp_conf_threshold0.5.ply``, and an existing cloud is only replaced with
``--overwrite``) and prints one JSON object per scan (with DTU metrics when ``--dtu-gt`` is given; values
that are not finite are ``null``). Scans are read, fused and evaluated by :mod:`mscvp_lit.export`, as in
the test loop. The options that override a setting come from the settings dataclasses
(:func:`mscvp_lit.fusion.presets.setting_flags`).

Exit status: 0 when every cloud has points; 3 when a cloud has none (it is still written and reported,
with a warning on stderr naming the likely cause and the option to change); 2 on an error.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import torch

from mscvp_lit.app.run_summary import fewest_agreeing_views
from mscvp_lit.export import (
    DTUEvaluator,
    RunLayout,
    ScanFusion,
    fuse_and_evaluate,
    load_run_scan,
    run_scans,
)
from mscvp_lit.formats import finite_or_none
from mscvp_lit.fusion.api import fusion_settings
from mscvp_lit.fusion.presets import FUSION_PRESETS, FusionSettings, setting_flags

EMPTY_CLOUD_STATUS = 3
"""The exit status when a fused cloud has no point."""

EPILOG = (
    "exit status: 0 when every cloud has points; 3 when a cloud has 0 points (it is still written and "
    "reported, and a warning on stderr names the likely cause: too few views for --min-views, or a "
    "confidence below --conf-threshold); 2 on an error"
)


def cloud_name(scan: str, preset: str, overrides: dict[str, object]) -> str:
    """``<scan>_<preset>[_<key><value>...]``: other settings never share a file."""
    return "_".join([scan, preset] + [f"{k}{v}" for k, v in sorted(overrides.items()) if v is not None])


def empty_cloud_warning(scan: str, preset: str, settings: FusionSettings, num_views: int) -> str:
    """The warning for a scan that fused no point: which setting most likely removed every pixel."""
    values = settings.as_kwargs()
    needed = fewest_agreeing_views(values)
    head = f"warning: {scan}: the fused cloud has 0 points (--preset {preset}, {num_views} view(s)): "
    if needed is not None and num_views - 1 < needed:
        fix = f"--min-views {num_views - 1}" if num_views >= 2 else "a test run with more views"
        return (
            head + f"a pixel is kept only where min_views={needed} other views agree, and the run holds "
            f"{num_views} view(s) of the scan (the test run's trainer.limit_test_batches may have cut "
            f"them): pass {fix}, or test more views"
        )
    conf = values.get("conf_threshold")
    lower = f"--conf-threshold {round(conf / 2, 3)}" if isinstance(conf, float | int) else "looser thresholds"
    return (
        head + "no pixel passed the checks, likely a low confidence (an untrained or short-trained "
        f"network): pass e.g. {lower}"
    )


def _checked_scans(run_dir: Path, asked: Sequence[str] | None) -> list[str]:
    """The scans to fuse: ``asked`` (each must have depth maps in the run), else all of the run's."""
    if not run_dir.is_dir():
        raise FileNotFoundError(
            f"--run-dir {run_dir} does not exist: give the output folder of a test run (it holds depth/, "
            "confidence/ and cams/)"
        )
    available = run_scans(run_dir)
    if not asked:
        return available
    unknown = [scan for scan in asked if scan not in available]
    if unknown:
        listed = ", ".join(available) if available else "none"
        raise ValueError(
            f"--scans {' '.join(unknown)}: no depth maps of {'that scan' if len(unknown) == 1 else 'those scans'} "
            f"in {run_dir / 'depth'}; the run holds: {listed} (pass those, or leave --scans out to fuse all)"
        )
    return list(asked)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m mscvp_lit.export", description=__doc__.split("\n")[0], epilog=EPILOG
    )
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
    empty = []
    try:
        fusion = ScanFusion(args.preset, fusion_settings(args.preset, **overrides))
        evaluator = DTUEvaluator(Path(args.dtu_gt)) if args.dtu_gt else None
        scans = _checked_scans(Path(args.run_dir), args.scans)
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
            if report["num_points"] == 0:
                warning = empty_cloud_warning(scan, args.preset, fusion.settings, report["num_views"])
                print(warning, file=sys.stderr)
                empty.append(scan)
    except (OSError, ValueError, KeyError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return EMPTY_CLOUD_STATUS if empty else 0


if __name__ == "__main__":
    raise SystemExit(main())
