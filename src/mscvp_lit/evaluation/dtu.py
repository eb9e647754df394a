"""DTU point-cloud metrics, following the official MATLAB evaluation (BaseEvalMain_web.m,
PointCompareMain.m, reducePts_haa.m, ComputeStat_web.m).

1. The reconstruction is thinned to ``thin`` mm (greedy, random order; seeded here).
2. Accuracy: distance from each reconstruction point to the nearest reference (STL) point, averaged over
   the points inside the observation mask (1-based voxel ``round((x - BB_min) / Res + 1)`` inside the
   grid and ``ObsMask`` true) with distance < ``max_dist``.
3. Completeness: distance from each reference point to the nearest reconstruction point, averaged over
   the reference points above the plane (``P . [x y z 1] > 0``) with distance < ``max_dist``.
4. overall = (acc + comp) / 2.

The official distance search (``MaxDistCP`` with ``MaxDist = 60`` in PointCompareMain.m) works on
blocks of 60 mm tiling the box ``[BB_min, BB_min + (floor((BB_max - BB_min) / 60) + 1) * 60)``; points
outside it get the maximum distance and so never count. This is reproduced (``search_block``); inside the
box the block search equals an exact nearest-neighbour search, which is what a KD-tree gives here. The
20 mm outlier cut is ComputeStat_web.m's ``MaxDist = 20``.

CLI: ``python -m mscvp_lit.evaluation.dtu --ply PLY --dtu-gt ROOT --scan N`` prints the metrics as JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from mscvp_lit.evaluation.cloud import as_points, nearest_distances, thin_points
from mscvp_lit.evaluation.dtu_io import ObservationMask, dtu_gt_paths, load_dtu_gt, load_ply_points


def _matlab_round(values: np.ndarray) -> np.ndarray:
    """MATLAB ``round``: halves away from zero."""
    return np.sign(values) * np.floor(np.abs(values) + 0.5)


def _as_obs_mask(obs_mask: ObservationMask | Mapping[str, Any]) -> ObservationMask:
    if isinstance(obs_mask, ObservationMask):
        return obs_mask
    missing = [k for k in ("ObsMask", "BB", "Res") if k not in obs_mask]
    if missing:
        raise ValueError(f"obs_mask mapping lacks {missing}; expected keys ObsMask, BB, Res")
    return ObservationMask(
        mask=np.asarray(obs_mask["ObsMask"]).astype(bool),
        bb=np.asarray(obs_mask["BB"], dtype=np.float64).reshape(2, 3),
        res=float(np.asarray(obs_mask["Res"]).reshape(-1)[0]),
    )


def in_observation_mask(points: np.ndarray, obs_mask: ObservationMask) -> np.ndarray:
    """Bool [N]: the point's voxel lies inside the grid and the mask is true there."""
    index = _matlab_round((points - obs_mask.bb[0]) / obs_mask.res + 1.0).astype(np.int64) - 1
    shape = np.asarray(obs_mask.mask.shape)
    inside = np.all((index >= 0) & (index < shape), axis=1)
    result = np.zeros(len(points), dtype=bool)
    idx = index[inside]
    result[inside] = obs_mask.mask[idx[:, 0], idx[:, 1], idx[:, 2]]
    return result


def in_search_box(points: np.ndarray, bb: np.ndarray, block: float) -> np.ndarray:
    """Bool [N]: inside the box tiled by the official block-wise distance search (blocks of ``block``)."""
    blocks = np.floor((bb[1] - bb[0]) / block) + 1
    low, high = bb[0], bb[0] + blocks * block
    return np.all((points >= low) & (points < high), axis=1)


def above_plane(points: np.ndarray, plane: np.ndarray) -> np.ndarray:
    """Bool [N]: ``plane . [x y z 1] > 0``."""
    return points @ plane[:3] + plane[3] > 0


def _mean_or_nan(values: np.ndarray) -> float:
    return float(values.mean()) if values.size else float("nan")


def evaluate(
    points: np.ndarray,
    stl_points: np.ndarray,
    obs_mask: ObservationMask | Mapping[str, Any],
    plane: np.ndarray | Sequence[float],
    *,
    thin: float = 0.2,
    max_dist: float = 20.0,
    seed: int = 0,
    search_block: float = 60.0,
) -> dict[str, float]:
    """DTU accuracy, completeness and overall (scene units, mm) of one reconstruction.

    Args:
        points: [N,3] reconstruction. stl_points: [M,3] reference points.
        obs_mask: :class:`ObservationMask` or a mapping with ``ObsMask``, ``BB``, ``Res`` (as loaded from
            ``ObsMask{N}_10.mat``). plane: the 4-vector ``P`` of ``Plane{N}.mat``.
        thin: thinning distance (<= 0 disables thinning). max_dist: distances at or above it are ignored.
        seed: seed of the thinning order.
        search_block: block size of the official distance search (fixes the box points must lie in).
    Returns:
        dict with ``acc``, ``comp``, ``overall`` and the point counts behind them (NaN where no point counts).
    """
    data = as_points(points, "points")
    stl = as_points(stl_points, "stl_points")
    mask = _as_obs_mask(obs_mask)
    plane_vec = np.asarray(plane, dtype=np.float64).reshape(-1)
    if plane_vec.shape != (4,):
        raise ValueError(f"plane must have 4 entries, got {plane_vec.size}")
    if thin > 0 and len(data):
        data = data[thin_points(data, thin, seed=seed)]
    dist_data = nearest_distances(data, stl, max_dist=max_dist)
    dist_data[~in_search_box(data, mask.bb, search_block)] = np.inf
    dist_stl = nearest_distances(stl, data, max_dist=max_dist)
    dist_stl[~in_search_box(stl, mask.bb, search_block)] = np.inf
    acc_values = dist_data[in_observation_mask(data, mask) & (dist_data < max_dist)]
    comp_values = dist_stl[above_plane(stl, plane_vec) & (dist_stl < max_dist)]
    acc, comp = _mean_or_nan(acc_values), _mean_or_nan(comp_values)
    return {
        "acc": acc,
        "comp": comp,
        "overall": (acc + comp) / 2.0,
        "num_points": len(points),
        "num_thinned": len(data),
        "num_acc": int(acc_values.size),
        "num_comp": int(comp_values.size),
    }


def evaluate_scan(
    points: np.ndarray,
    dtu_gt_root: str,
    scan: str | int,
    *,
    thin: float = 0.2,
    max_dist: float = 20.0,
    seed: int = 0,
) -> dict[str, float]:
    """:func:`evaluate` against the ground truth of ``scan`` under ``dtu_gt_root``."""
    stl, obs_mask, plane = load_dtu_gt(dtu_gt_root, scan)
    return evaluate(points, stl, obs_mask, plane, thin=thin, max_dist=max_dist, seed=seed)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m mscvp_lit.evaluation.dtu", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--ply", required=True, help="reconstructed point cloud (PLY)")
    parser.add_argument("--dtu-gt", required=True, help="DTU evaluation root (Points/, ObsMask/)")
    parser.add_argument("--scan", required=True, help="DTU scan number (24 or scan24)")
    parser.add_argument("--thin", type=float, default=0.2, help="thinning distance in mm (default 0.2)")
    parser.add_argument("--max-dist", type=float, default=20.0, help="outlier distance in mm (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the thinning order")
    args = parser.parse_args(argv)
    if args.thin < 0 or not args.max_dist > 0:
        parser.error(f"--thin must be >= 0 and --max-dist > 0, got {args.thin} and {args.max_dist}")
    try:
        points = load_ply_points(args.ply)
        metrics = evaluate_scan(
            points, args.dtu_gt, args.scan, thin=args.thin, max_dist=args.max_dist, seed=args.seed
        )
    except (FileNotFoundError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    report: dict[str, Any] = {
        "scan": str(args.scan),
        "ply": args.ply,
        **metrics,
        "gt_files": {k: str(v) for k, v in dtu_gt_paths(args.dtu_gt, args.scan).items()},
    }
    # JSON has no NaN: a metric with no point to count is null
    finite = {k: None if isinstance(v, float) and not math.isfinite(v) else v for k, v in report.items()}
    print(json.dumps(finite, indent=2, allow_nan=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
