"""Accuracy / completeness of a fused cloud against back-projected ground-truth depth maps, for scenes
with GT depth but no reference cloud (BlendedMVS, HoloLens)."""

from __future__ import annotations

import numpy as np

from mscvp_lit.evaluation.cloud import as_points, nearest_distances


def backproject_depth(
    depth: np.ndarray, intrinsic: np.ndarray, extrinsic: np.ndarray, mask: np.ndarray | None = None
) -> np.ndarray:
    """World points [N,3] of the pixels with depth > 0 (and ``mask`` true) of depth [H,W].

    intrinsic [3,3], extrinsic [4,4] world-to-camera.
    """
    valid = depth > 0
    if mask is not None:
        valid &= mask.astype(bool)
    ys, xs = np.nonzero(valid)
    d = depth[ys, xs].astype(np.float64)
    pix = np.stack([xs, ys, np.ones_like(xs)], axis=0).astype(np.float64)
    cam = np.linalg.inv(intrinsic.astype(np.float64)) @ pix * d[None]
    cam_to_world = np.linalg.inv(extrinsic.astype(np.float64))
    return (cam_to_world[:3, :3] @ cam + cam_to_world[:3, 3:4]).T


def subsample(points: np.ndarray, max_points: int, seed: int = 0) -> np.ndarray:
    """At most ``max_points`` rows of ``points``, chosen uniformly at random (seeded)."""
    if len(points) <= max_points:
        return points
    index = np.random.default_rng(seed).choice(len(points), size=max_points, replace=False)
    return points[np.sort(index)]


def compare_to_reference(
    points: np.ndarray, reference: np.ndarray, max_dist: float | None = None
) -> dict[str, float]:
    """Mean nearest-neighbour distance reconstruction -> reference (acc) and reference -> reconstruction
    (comp); distances >= ``max_dist`` are ignored when it is given. overall = (acc + comp) / 2."""
    data = as_points(points, "points")
    ref = as_points(reference, "reference")
    limit = np.inf if max_dist is None else float(max_dist)
    d_acc = nearest_distances(data, ref, max_dist=limit) if len(data) else np.zeros(0)
    d_comp = nearest_distances(ref, data, max_dist=limit) if len(ref) else np.zeros(0)
    d_acc, d_comp = d_acc[np.isfinite(d_acc)], d_comp[np.isfinite(d_comp)]
    acc = float(d_acc.mean()) if d_acc.size else float("nan")
    comp = float(d_comp.mean()) if d_comp.size else float("nan")
    return {
        "acc": acc,
        "comp": comp,
        "overall": (acc + comp) / 2.0,
        "num_acc": int(d_acc.size),
        "num_comp": int(d_comp.size),
    }
