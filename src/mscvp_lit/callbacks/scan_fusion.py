"""Fusion and point-cloud evaluation of one scan's buffered view records."""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch

from mscvp_lit.callbacks.records import ViewRecord
from mscvp_lit.evaluation.gt_depth import backproject_depth, compare_to_reference, subsample
from mscvp_lit.fusion import fuse


def source_indices(
    scan: str, views: Sequence[int], pairs: Mapping[int, Sequence[int]] | None
) -> list[list[int]]:
    """Per view (in ``views`` order), the indices into ``views`` of its pair.txt sources that were tested.

    Without pairs every other view is a source (with a warning).
    """
    position = {v: i for i, v in enumerate(views)}
    if pairs is None:
        warnings.warn(f"{scan}: no pair list available, checking every view against all others", stacklevel=2)
        return [[j for j in range(len(views)) if j != i] for i in range(len(views))]
    result = []
    for view in views:
        if view not in pairs:
            raise KeyError(f"{scan}: view {view} has no entry in the scan's pair list")
        result.append([position[s] for s in pairs[view] if s in position and s != view])
    return result


def stack_records(scan: str, records: Sequence[ViewRecord]) -> dict[str, np.ndarray]:
    """Stack records (all of one size) into [V,...] arrays."""
    sizes = {r.depth.shape for r in records}
    if len(sizes) != 1:
        raise ValueError(
            f"{scan}: views have different depth-map sizes {sorted(sizes)}; cannot fuse them together"
        )
    return {
        "depths": np.stack([r.depth for r in records]),
        "confidences": np.stack([r.confidence for r in records]),
        "intrinsics": np.stack([r.intrinsic for r in records]),
        "extrinsics": np.stack([r.extrinsic for r in records]),
        "images": np.stack([r.image for r in records]),
    }


def fuse_records(
    scan: str,
    records: Sequence[ViewRecord],
    pairs: Mapping[int, Sequence[int]] | None,
    preset: str,
    overrides: Mapping[str, Any] | None = None,
    device: torch.device | str = "cpu",
) -> tuple[np.ndarray, np.ndarray]:
    """Fuse a scan's views (sorted by view id) on ``device`` with a fusion preset and threshold overrides:
    points [N,3] float32, colors [N,3] uint8."""
    records = sorted(records, key=lambda r: r.view)
    arrays = stack_records(scan, records)
    sources = source_indices(scan, [r.view for r in records], pairs)
    tensors = {k: torch.from_numpy(v).to(device) for k, v in arrays.items()}
    return fuse(
        tensors["depths"],
        tensors["confidences"],
        tensors["intrinsics"],
        tensors["extrinsics"],
        sources,
        tensors["images"],
        preset=preset,
        **dict(overrides or {}),
    )


def gt_depth_metrics(
    points: np.ndarray,
    records: Sequence[ViewRecord],
    *,
    max_points: int = 2_000_000,
    max_dist: float | None = None,
    seed: int = 0,
) -> dict[str, float] | None:
    """Accuracy / completeness of ``points`` against the back-projected GT depth of the records that have
    it (None when none has). At most ``max_points`` GT points are used (uniform random subset, seeded)."""
    clouds = [
        backproject_depth(r.depth_gt, r.intrinsic, r.extrinsic)
        for r in sorted(records, key=lambda r: r.view)
        if r.depth_gt is not None and (r.depth_gt > 0).any()
    ]
    if not clouds:
        return None
    reference = subsample(np.concatenate(clouds), max_points, seed=seed)
    return compare_to_reference(points, reference, max_dist=max_dist)
