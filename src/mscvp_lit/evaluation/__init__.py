"""Point-cloud evaluation: DTU metrics (official procedure) and comparison with GT-depth clouds."""

from mscvp_lit.evaluation.cloud import nearest_distances, thin_points
from mscvp_lit.evaluation.dtu import evaluate, evaluate_scan
from mscvp_lit.evaluation.dtu_io import (
    ObservationMask,
    load_dtu_gt,
    load_obs_mask,
    load_plane,
    load_ply_points,
)
from mscvp_lit.evaluation.gt_depth import backproject_depth, compare_to_reference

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
