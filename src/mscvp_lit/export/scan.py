"""One scan's tested views as stacked arrays: what fusion and point-cloud evaluation read, built from the
test loop's records (:meth:`ScanViews.from_records`) or from a finished run (``run_dir.load_run_scan``)."""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from mscvp_lit.export.records import ViewRecord


def source_indices(
    scan: str, views: Sequence[int], pairs: Mapping[int, Sequence[int]] | None
) -> list[list[int]]:
    """Per view (in ``views`` order), the indices into ``views`` of its pair-list sources that were tested.

    ``pairs``: view id -> source view ids, best first. Without pairs every other view is a source (with
    a warning).
    """
    position = {v: i for i, v in enumerate(views)}
    if pairs is None:
        warnings.warn(f"{scan}: no pair list available, checking every view against all others", stacklevel=2)
        return [[j for j in range(len(views)) if j != i] for i in range(len(views))]
    missing = [v for v in views if v not in pairs]
    if missing:
        raise ValueError(f"{scan}: view(s) {missing} have no entry in the scan's pair list")
    return [[position[s] for s in pairs[v] if s in position and s != v] for v in views]


@dataclass
class ScanViews:
    """The tested views of one scan, sorted by view id.

    views: [V] view ids. depths, confidences: [V,H,W] float32. intrinsics: [V,3,3] float64 at the depth
    maps' size; extrinsics: [V,4,4] float64 world-to-camera. images: [V,H,W,3] uint8 RGB or None (grey
    points). sources: per view, the indices into ``views`` of its tested sources, best first.
    depth_gt: [V,H,W] float32 ground-truth depth (0 where unknown) or None.
    """

    scan: str
    views: list[int]
    depths: np.ndarray
    confidences: np.ndarray
    intrinsics: np.ndarray
    extrinsics: np.ndarray
    images: np.ndarray | None
    sources: list[list[int]]
    depth_gt: np.ndarray | None = None

    @classmethod
    def from_records(
        cls, scan: str, records: Sequence[ViewRecord], pairs: Mapping[int, Sequence[int]] | None
    ) -> ScanViews:
        """Stack the test loop's records of ``scan`` (all of one size); ``pairs``: view id -> source ids."""
        records = sorted(records, key=lambda r: r.view)
        sizes = {r.depth.shape for r in records}
        if len(sizes) != 1:
            raise ValueError(
                f"{scan}: views have different depth-map sizes {sorted(sizes)}; cannot fuse them together"
            )
        views = [r.view for r in records]
        depth_gt = None
        if any(r.depth_gt is not None for r in records):
            depth_gt = np.stack(
                [r.depth_gt if r.depth_gt is not None else np.zeros_like(r.depth) for r in records]
            )
        return cls(
            scan=scan,
            views=views,
            depths=np.stack([r.depth for r in records]),
            confidences=np.stack([r.confidence for r in records]),
            intrinsics=np.stack([r.intrinsic for r in records]),
            extrinsics=np.stack([r.extrinsic for r in records]),
            images=np.stack([r.image for r in records]),
            sources=source_indices(scan, views, pairs),
            depth_gt=depth_gt,
        )
