"""How much DHS3's interval solver changes the depth: the released rule against the default one.

The released code (CVP-MVSNet ``calDepthHypo``) takes the MEAN of the per-pixel 1-pixel intervals over
all pixels and leaves the band unclamped (``solver=official``); the default (``solver=least_squares``)
takes the median over well-conditioned pixels and keeps the band inside the depth range. This script
runs one network both ways on the same inputs and weights and reports, per DHS3 level, the interval
each rule chose and the depth difference between the two outputs.

    python scripts/dhs3_solver.py fixtures --fixtures FIXTURE_DIR --out solver_fixtures.json
    python scripts/dhs3_solver.py depth-maps RUN_A/depth/scan24 RUN_B/depth/scan24 [--gt-dir DIR]

``fixtures`` uses the official-network fixtures (test mode; their weights are random, so only the
difference between the rules means something, not either one's error). ``depth-maps`` compares two
runs' written depth maps (e.g. the faithful evaluation of a DTU view with and without
``model.net.plan.levels.stage2.strategy.solver=least_squares``) and, with ``--gt-dir``, scores both.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mscvp_lit.models.components.hypotheses import EpipolarHypotheses

TEST_FIXTURES = ("cvp_mvsnet_test", "mscvp_mvsnet_test")


def _set_solver(model: torch.nn.Module, solver: str) -> int:
    """Switch every DHS3 strategy of ``model`` to ``solver`` (with that solver's defaults); returns how many."""
    count = 0
    for module in model.modules():
        if isinstance(module, EpipolarHypotheses):
            module.solver = solver  # type: ignore[assignment]
            module.interval_statistic = "mean" if solver == "official" else "median"
            module.keep_valid = solver != "official"
            count += 1
    return count


def _run(model: torch.nn.Module, inputs: dict[str, Any]) -> tuple[list[torch.Tensor], list[float]]:
    """Depth maps (finest first) and the interval every DHS3 call chose (call order: coarse to fine)."""
    intervals: list[float] = []
    original = EpipolarHypotheses.interval

    def recording(self: EpipolarHypotheses, ctx: Any, depth_up: torch.Tensor) -> torch.Tensor:
        delta = original(self, ctx, depth_up)
        intervals.append(float(delta.double().mean()))
        return delta

    EpipolarHypotheses.interval = recording  # type: ignore[method-assign]
    try:
        with torch.no_grad():
            outputs = model(**inputs)
    finally:
        EpipolarHypotheses.interval = original  # type: ignore[method-assign]
    return [d.detach().double() for d in outputs["depth_est_list"]], intervals


def compare_fixtures(fixtures: Path) -> dict[str, Any]:
    from mscvp_lit.compat import OfficialModel

    report: dict[str, Any] = {}
    for name in TEST_FIXTURES:
        fixture = torch.load(fixtures / f"{name}.pt", weights_only=True)
        weights = torch.load(fixtures / fixture["state_dict_file"], weights_only=True)["state_dict"]
        args = fixture["args"]
        model = OfficialModel(fixture["variant"], args["nsrc"], args["nscale"], args["mode"])
        model.load_state_dict(weights)
        model.eval()
        official_depths, official_intervals = _run(model, fixture["inputs"])
        switched = _set_solver(model, "least_squares")
        default_depths, default_intervals = _run(model, fixture["inputs"])
        reference = [d.double() for d in fixture["outputs"]["depth_est_list"]]
        levels = []
        for i, (a, b, ref) in enumerate(zip(official_depths, default_depths, reference, strict=True)):
            diff = (a - b).abs()
            levels.append(
                {
                    "level_finest_first": i,
                    "size": list(a.shape[-2:]),
                    "median_abs_diff_mm": float(diff.median()),
                    "mean_abs_diff_mm": float(diff.mean()),
                    "max_abs_diff_mm": float(diff.max()),
                    "official_rule_vs_fixture_max_mm": float((a - ref).abs().max()),
                }
            )
        report[name] = {
            "dhs3_strategies": switched,
            "interval_mm_official_rule": official_intervals,
            "interval_mm_default_rule": default_intervals,
            "levels": levels,
        }
    return report


def _read_depth(path: Path) -> np.ndarray:
    from mscvp_lit.formats import read_pfm

    return np.asarray(read_pfm(path), dtype=np.float64)


def compare_depth_maps(a_dir: Path, b_dir: Path, gt_dir: Path | None) -> dict[str, Any]:
    report: dict[str, Any] = {"views": []}
    for a_path in sorted(a_dir.glob("*.pfm")):
        b_path = b_dir / a_path.name
        if not b_path.is_file():
            raise SystemExit(f"{b_path} is missing: both runs must have written the same views")
        a, b = _read_depth(a_path), _read_depth(b_path)
        valid = np.isfinite(a) & np.isfinite(b) & (a > 0) & (b > 0)
        diff = np.abs(a - b)[valid]
        view: dict[str, Any] = {
            "view": a_path.stem,
            "valid_share": float(valid.mean()),
            "median_abs_diff_mm": float(np.median(diff)),
            "mean_abs_diff_mm": float(diff.mean()),
            "share_over_1mm": float((diff > 1.0).mean()),
        }
        if gt_dir is not None:
            gt = _read_depth(gt_dir / a_path.name)
            known = valid & (gt > 0)
            view["mae_a_mm"] = float(np.abs(a - gt)[known].mean())
            view["mae_b_mm"] = float(np.abs(b - gt)[known].mean())
        report["views"].append(view)
    if not report["views"]:
        raise SystemExit(f"no .pfm depth maps in {a_dir}")
    return report


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    fix = sub.add_parser("fixtures", help="both rules on the official-network test fixtures")
    fix.add_argument("--fixtures", type=Path, required=True)
    fix.add_argument("--out", type=Path)
    maps = sub.add_parser("depth-maps", help="two runs' depth maps of the same views")
    maps.add_argument("a_dir", type=Path)
    maps.add_argument("b_dir", type=Path)
    maps.add_argument("--gt-dir", type=Path)
    maps.add_argument("--out", type=Path)
    args = parser.parse_args()
    if args.command == "fixtures":
        report = compare_fixtures(args.fixtures)
    else:
        report = compare_depth_maps(args.a_dir, args.b_dir, args.gt_dir)
    text = json.dumps(report, indent=2)
    print(text)
    if args.out is not None:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
