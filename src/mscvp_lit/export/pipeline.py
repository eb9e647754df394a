"""Fuse one scan, write its cloud and evaluate it: the step the test loop and
``python -m mscvp_lit.export --run-dir`` share."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from mscvp_lit.export.evaluators import PointCloudEvaluator
from mscvp_lit.export.scan import ScanViews
from mscvp_lit.export.scan_fusion import ScanFusion
from mscvp_lit.formats import write_ply


def fuse_and_evaluate(
    scan: ScanViews,
    fusion: ScanFusion,
    evaluator: PointCloudEvaluator | None,
    ply: Path,
    device: torch.device | str = "cpu",
) -> dict[str, Any]:
    """Fuse ``scan`` on ``device``, write the cloud to ``ply`` and return ``num_views``, ``num_points``
    and the evaluator's metrics."""
    points, colors = fusion.fuse(scan, device)
    write_ply(ply, points, colors)
    metrics: dict[str, Any] = {"num_views": len(scan.views), "num_points": len(points)}
    if evaluator is not None:
        metrics.update(evaluator.evaluate(points, scan))
    return metrics
