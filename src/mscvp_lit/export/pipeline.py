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
    """Fuse ``scan`` on ``device``, write the cloud to ``ply`` and return ``num_views``, ``num_points``,
    the cloud's density (:func:`cloud_density`) and the evaluator's metrics."""
    points, colors = fusion.fuse(scan, device)
    write_ply(ply, points, colors)
    metrics: dict[str, Any] = {"num_views": len(scan.views), "num_points": len(points)}
    metrics.update(cloud_density(scan, len(points), fusion.settings.conf_threshold))
    if evaluator is not None:
        metrics.update(evaluator.evaluate(points, scan))
    return metrics


def cloud_density(scan: ScanViews, num_points: int, conf_threshold: float) -> dict[str, float]:
    """How much of the views the cloud keeps: ``points_per_view``, ``fused_pixel_share`` (points over
    the views' pixels; each fused point stands for one reference pixel) and ``confident_pixel_share``
    (pixels with a positive depth whose confidence reaches ``conf_threshold``, the fusion's first check):
    a small fused share with a large confident share means the views' depths disagree."""
    pixels = max(int(scan.depths.size), 1)
    confident = (scan.depths > 0) & (scan.confidences >= conf_threshold)
    return {
        "points_per_view": num_points / max(len(scan.views), 1),
        "fused_pixel_share": num_points / pixels,
        "confident_pixel_share": float(confident.mean()) if scan.depths.size else 0.0,
    }
