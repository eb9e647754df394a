"""Point-cloud evaluation: DTU metrics (official procedure) and comparison with GT-depth clouds."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from mscvp_lit.evaluation.cloud import nearest_distances, thin_points
from mscvp_lit.evaluation.dtu_io import (
    ObservationMask,
    load_dtu_gt,
    load_obs_mask,
    load_plane,
    load_ply_points,
)
from mscvp_lit.evaluation.gt_depth import backproject_depth, compare_to_reference

if TYPE_CHECKING:
    from mscvp_lit.evaluation.dtu import evaluate, evaluate_scan


def __getattr__(name: str) -> Any:
    # imported on first use, so that `python -m mscvp_lit.evaluation.dtu` runs a module not yet imported
    if name in ("evaluate", "evaluate_scan"):
        from mscvp_lit.evaluation import dtu

        return getattr(dtu, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "ObservationMask",
    "backproject_depth",
    "compare_to_reference",
    "evaluate",
    "evaluate_scan",
    "load_dtu_gt",
    "load_obs_mask",
    "load_plane",
    "load_ply_points",
    "nearest_distances",
    "thin_points",
]
