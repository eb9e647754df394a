"""Geometric sanity check of a dataset: does a reference depth map, moved into a source camera, agree
with the source's own depth map? Catches wrong pose conventions, units and intrinsics."""

from __future__ import annotations

import numpy as np


def depth_agreement(
    depth_ref: np.ndarray,
    k_ref: np.ndarray,
    ext_ref: np.ndarray,
    depth_src: np.ndarray,
    k_src: np.ndarray,
    ext_src: np.ndarray,
    rel_tol: float = 0.01,
) -> tuple[float, int]:
    """Fraction of valid reference pixels whose depth, projected into the source (nearest pixel, pixel
    centres at integer coordinates), agrees with the source depth within ``rel_tol``.

    depth_ref [H, W], depth_src [H', W'] (0 = invalid); K [3, 3]; world-to-camera [4, 4].
    Returns (fraction agreeing, number of reference pixels landing on valid source depth).
    """
    v, u = np.nonzero(depth_ref > 0)
    z = depth_ref[v, u].astype(np.float64)
    pix = np.stack([u, v, np.ones_like(u)], axis=0).astype(np.float64)
    cam = np.linalg.inv(k_ref) @ pix * z
    world = np.linalg.inv(ext_ref) @ np.vstack([cam, np.ones_like(z)])
    src = (ext_src @ world)[:3]
    front = src[2] > 1e-6
    proj = k_src @ src[:, front]
    us = np.rint(proj[0] / proj[2]).astype(np.int64)
    vs = np.rint(proj[1] / proj[2]).astype(np.int64)
    height, width = depth_src.shape
    inside = (us >= 0) & (us < width) & (vs >= 0) & (vs < height)
    z_proj = src[2, front][inside]
    z_src = depth_src[vs[inside], us[inside]]
    valid = z_src > 0
    if not valid.any():
        return 0.0, 0
    agree = np.abs(z_proj[valid] - z_src[valid]) <= rel_tol * z_src[valid]
    return float(agree.mean()), int(valid.sum())
