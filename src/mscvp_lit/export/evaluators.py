"""Point-cloud evaluation of a fused scan, chosen by name in the config (``evaluator``):

- ``dtu``: the official DTU procedure against the point clouds under ``dtu_gt_root`` (``acc``, ``comp``,
  ``overall`` and their point counts); without a ``dtu_gt_root`` nothing is evaluated (with a warning).
- ``gt_depth``: against the cloud back-projected from the test set's ground-truth depth (``gt_acc``,
  ``gt_comp``, ``gt_overall``, ...), for data with GT depth but no reference cloud.
- ``none``: no point-cloud metrics.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Protocol

import numpy as np

from mscvp_lit.errors import ConfigError, DataFormatError
from mscvp_lit.evaluation.dtu import evaluate_scan
from mscvp_lit.evaluation.dtu_io import missing_gt_files, scan_number
from mscvp_lit.evaluation.gt_depth import backproject_depth, compare_to_reference, subsample
from mscvp_lit.export.scan import ScanViews

EVALUATORS = ("dtu", "gt_depth", "none")


class PointCloudEvaluator(Protocol):
    """Metrics of one fused scan against a reference."""

    name: ClassVar[str]
    uses_depth_gt: ClassVar[bool]  # reads ScanViews.depth_gt (the test loop keeps it only then)

    def check(self, scans: Sequence[str]) -> None:
        """Raise before testing when the reference of one of ``scans`` is missing."""

    def evaluate(self, points: np.ndarray, scan: ScanViews) -> dict[str, Any]:
        """Metrics of ``points`` [N,3] (empty when the scan has no reference)."""


@dataclass(frozen=True)
class DTUEvaluator:
    """DTU metrics (mm): thinning to ``thin``, outliers beyond ``max_dist``, seeded thinning order."""

    name: ClassVar[str] = "dtu"
    uses_depth_gt: ClassVar[bool] = False

    root: Path | None
    thin: float = 0.2
    max_dist: float = 20.0
    seed: int = 0

    def check(self, scans: Sequence[str]) -> None:
        """Raises :class:`DataFormatError` naming a missing folder or file, :class:`ConfigError` for a scan
        that is no DTU scan."""
        if self.root is None:
            warnings.warn(
                "evaluator dtu without dtu_gt_root: the clouds are fused but not evaluated", stacklevel=2
            )
            return
        hint = (
            "point data.dtu_gt_root at the DTU evaluation data (Points/stl, ObsMask), or set "
            "data.dtu_gt_root=null to test without point-cloud metrics"
        )
        if not self.root.is_dir():
            raise DataFormatError(self.root, "the DTU ground-truth folder does not exist", hint=hint)
        for scan in scans:
            try:
                scan_number(scan)
            except ValueError as err:
                raise ConfigError(
                    f"evaluator dtu: {err}; the DTU evaluation needs DTU scans, choose the gt_depth or none "
                    "evaluator for this data"
                ) from None
            missing = missing_gt_files(self.root, scan)
            if missing:
                raise DataFormatError(
                    missing[0],
                    f"DTU ground truth of {scan} is incomplete: missing "
                    + ", ".join(str(p) for p in missing),
                    hint=hint,
                )

    def evaluate(self, points: np.ndarray, scan: ScanViews) -> dict[str, Any]:
        if self.root is None:
            return {}
        return evaluate_scan(
            points, str(self.root), scan.scan, thin=self.thin, max_dist=self.max_dist, seed=self.seed
        )


@dataclass(frozen=True)
class GTDepthEvaluator:
    """Accuracy / completeness against the views' back-projected GT depth: at most ``max_points``
    reference points (uniform random subset, seeded), distances beyond ``max_dist`` ignored (None: none)."""

    name: ClassVar[str] = "gt_depth"
    uses_depth_gt: ClassVar[bool] = True

    max_points: int = 2_000_000
    max_dist: float | None = None
    seed: int = 0

    def check(self, scans: Sequence[str]) -> None:
        return None

    def evaluate(self, points: np.ndarray, scan: ScanViews) -> dict[str, Any]:
        if scan.depth_gt is None:
            return {}
        clouds = [
            backproject_depth(gt, k, e)
            for gt, k, e in zip(scan.depth_gt, scan.intrinsics, scan.extrinsics)
            if (gt > 0).any()
        ]
        if not clouds:
            return {}
        reference = subsample(np.concatenate(clouds), self.max_points, seed=self.seed)
        metrics = compare_to_reference(points, reference, max_dist=self.max_dist)
        return {f"gt_{k}": v for k, v in metrics.items()}


def make_evaluator(
    name: str,
    *,
    dtu_gt_root: str | Path | None = None,
    dtu_thin: float = 0.2,
    dtu_max_dist: float = 20.0,
    gt_max_points: int = 2_000_000,
    gt_max_dist: float | None = None,
    seed: int = 0,
) -> PointCloudEvaluator | None:
    """The evaluator called ``name`` (one of ``EVALUATORS``; ``none`` gives None)."""
    if name == "dtu":
        root = Path(dtu_gt_root) if dtu_gt_root else None
        return DTUEvaluator(root, thin=dtu_thin, max_dist=dtu_max_dist, seed=seed)
    if name == "gt_depth":
        return GTDepthEvaluator(max_points=gt_max_points, max_dist=gt_max_dist, seed=seed)
    if name == "none":
        return None
    raise ValueError(f"unknown point-cloud evaluator {name!r}; choose one of {list(EVALUATORS)}")
