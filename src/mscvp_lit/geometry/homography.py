"""Projection of reference pixels at hypothesised depths into source views (plane-sweep homography)."""

from __future__ import annotations

import torch
from torch import Tensor

# distance in pixels beyond the image border at which source coordinates are parked or clamped: more than
# the one-pixel footprint of bilinear sampling under either grid convention (align_corners True / False)
OUTSIDE = 3.0


def _projection_4x4(intrinsics: Tensor, extrinsics: Tensor) -> Tensor:
    """[..., 4, 4] matrix ``[K [R|t]; 0 0 0 1]`` from K [..., 3, 3] and world-to-camera E [..., 4, 4]."""
    proj = torch.zeros(*intrinsics.shape[:-2], 4, 4, dtype=intrinsics.dtype, device=intrinsics.device)
    proj[..., :3, :] = intrinsics @ extrinsics[..., :3, :]
    proj[..., 3, 3] = 1.0
    return proj


def reference_to_source_projection(
    ref_intrinsics: Tensor,
    ref_extrinsics: Tensor,
    src_intrinsics: Tensor,
    src_extrinsics: Tensor,
    dtype: torch.dtype = torch.float64,
) -> tuple[Tensor, Tensor]:
    """Rotation and translation that map ``depth * [x, y, 1]`` in the reference view to source pixels.

    ``P_src @ inv(P_ref)`` with ``P = [K [R|t]; 0 0 0 1]``; a source pixel (homogeneous) is
    ``rot @ [x, y, 1] * depth + trans``.

    Args:
        ref_intrinsics: [B, 3, 3]; ref_extrinsics: [B, 4, 4] world-to-camera.
        src_intrinsics: [B, S, 3, 3]; src_extrinsics: [B, S, 4, 4].
        dtype: precision of the computation (float32 reproduces the official code).
    Returns:
        rot [B, S, 3, 3] and trans [B, S, 3, 1], in ``dtype``.
    """
    ref_proj = _projection_4x4(ref_intrinsics.to(dtype), ref_extrinsics.to(dtype))
    src_proj = _projection_4x4(src_intrinsics.to(dtype), src_extrinsics.to(dtype))
    proj = src_proj @ torch.linalg.inv(ref_proj).unsqueeze(1)
    return proj[..., :3, :3], proj[..., :3, 3:4]


def source_pixel_coordinates(
    rot: Tensor, trans: Tensor, hypotheses: Tensor, height: int, width: int, rows: tuple[int, int]
) -> Tensor:
    """Source-view pixel coordinates of reference pixels at every hypothesised depth.

    Args:
        rot: [B, S, 3, 3], trans: [B, S, 3, 1] from :func:`reference_to_source_projection` (float32).
        hypotheses: [B, D, h, w] per-pixel depths or [B, D, 1, 1] planes (only ``rows`` of h are used).
        height, width: reference level size; rows: (start, stop) reference rows to project.
    Returns:
        [B, S, D, n, 2] (x, y) source pixel coordinates, n = (stop - start) * width, row-major. A point
        on or behind the source camera's image plane (depth <= 0 there, where the projection divides by
        zero or mirrors the point into the image) gets (-OUTSIDE, -OUTSIDE), outside the image, which
        bilinear sampling with zero padding reads as 0 (:func:`clamp_outside` bounds the rest).
    """
    start, stop = rows
    device, dtype = rot.device, rot.dtype
    y, x = torch.meshgrid(
        torch.arange(start, stop, dtype=dtype, device=device),
        torch.arange(0, width, dtype=dtype, device=device),
        indexing="ij",
    )
    xyz = torch.stack((x.reshape(-1), y.reshape(-1), torch.ones_like(x).reshape(-1)))  # [3, n]
    rot_xyz = rot @ xyz  # [B, S, 3, n]
    batch, num_depth = hypotheses.shape[:2]
    if hypotheses.shape[-2:] == (1, 1):
        depth = hypotheses.reshape(batch, 1, 1, num_depth, 1)
    else:
        depth = hypotheses[:, :, start:stop].reshape(batch, 1, 1, num_depth, -1)
    proj = rot_xyz.unsqueeze(3) * depth.to(dtype) + trans.unsqueeze(3)  # [B, S, 3, D, n]
    src_depth = proj[:, :, 2:3]
    in_front = src_depth > 0
    xy = proj[:, :, :2] / torch.where(in_front, src_depth, torch.ones_like(src_depth))
    xy = torch.where(in_front, xy, -OUTSIDE)
    return xy.permute(0, 1, 3, 4, 2)


def clamp_outside(xy: Tensor, height: int, width: int) -> Tensor:
    """Pixel coordinates [..., 2] clamped to [-OUTSIDE, size - 1 + OUTSIDE] (NaN stays NaN).

    Every coordinate beyond that range reads nothing under bilinear sampling with zero padding (with
    either grid convention), so the clamp changes no sample; it keeps huge or infinite values (a point
    just in front of the source camera) out of the sampler's integer index arithmetic.
    """
    high = torch.tensor([width - 1, height - 1], dtype=xy.dtype, device=xy.device) + OUTSIDE
    return torch.minimum(xy, high).clamp_min(-OUTSIDE)
