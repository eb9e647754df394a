"""Depth interval that moves a reference pixel's projection by a fixed pixel distance along its epipolar line."""

from __future__ import annotations

import math
from typing import Literal

import torch
from torch import Tensor

EpipolarSolver = Literal["least_squares", "official"]
IntervalStatistic = Literal["mean", "median"]


def _transform(matrix: Tensor, points: Tensor) -> Tensor:
    """[B, r, c] @ [B, c, n] -> [B, r, n]."""
    return matrix @ points


def _project_to_source(
    ref_cam_points: Tensor, ref_extrinsics: Tensor, src_intrinsics: Tensor, src_extrinsics: Tensor
) -> tuple[Tensor, Tensor]:
    """Reference camera-frame points [B, 3, n] -> (source pixels [B, 3, n] with w=1, source depth [B, n])."""
    ones = torch.ones_like(ref_cam_points[:, :1])
    world = _transform(torch.linalg.inv(ref_extrinsics), torch.cat((ref_cam_points, ones), dim=1))
    src_cam = _transform(src_extrinsics, world)[:, :3]
    pix = _transform(src_intrinsics, src_cam)
    src_depth = pix[:, 2].clone()
    return pix / src_depth.unsqueeze(1), src_depth


def _baseline_angle_sine(
    pixels: Tensor, k_ref_inv: Tensor, ref_extrinsics: Tensor, src_extrinsics: Tensor
) -> Tensor:
    """Sine of the angle between each reference ray and the baseline, [B, n] (0 at the epipoles).

    ``pixels`` [B, 3, n] homogeneous reference pixels; the baseline runs from the reference camera
    centre to the source camera centre, both in the reference camera frame.
    """
    rays = _transform(k_ref_inv, pixels)
    src_centre = -src_extrinsics[:, :3, :3].transpose(1, 2) @ src_extrinsics[:, :3, 3:]
    baseline = (ref_extrinsics[:, :3, :3] @ src_centre + ref_extrinsics[:, :3, 3:]).expand_as(rays)
    cross = torch.linalg.cross(rays, baseline, dim=1)
    return cross.norm(dim=1) / (rays.norm(dim=1) * baseline.norm(dim=1))


@torch.no_grad()
def epipolar_pixel_intervals(
    depth: Tensor,
    ref_intrinsics: Tensor,
    ref_extrinsics: Tensor,
    src_intrinsics: Tensor,
    src_extrinsics: Tensor,
    pixel_interval: float = 1.0,
    solver: EpipolarSolver = "least_squares",
    min_baseline_angle: float = 0.0,
) -> tuple[Tensor, Tensor]:
    """Per-pixel depth change that shifts the pixel's projection by ``pixel_interval`` source pixels.

    For every reference pixel at depth ``d`` the point is projected into the source view; the
    projection of ``d + 1`` gives the epipolar direction; the source ray through the point moved
    ``pixel_interval`` pixels along that direction (towards +x) is intersected with the reference
    ray, and the depth difference to ``d`` is the pixel's interval. Computed in float64.

    Args:
        depth: [B, h, w] reference depth.
        ref_intrinsics: [B, 3, 3] K at the level's resolution; ref_extrinsics: [B, 4, 4] world-to-camera.
        src_intrinsics: [B, 3, 3], src_extrinsics: [B, 4, 4] of ONE source view.
        pixel_interval: displacement along the epipolar line, in source pixels.
        solver: "least_squares" intersects the rays using all three homogeneous rows (robust for any
            baseline); "official" solves only the y and w rows, as the released CVP-MVSNet code does
            (singular for purely horizontal epipolar geometry).
        min_baseline_angle: degrees; a pixel is well conditioned when its reference ray is at least
            this far from the baseline (near an epipole a depth change barely moves the projection and
            the interval grows without bound), the point lies in front of the source camera and the
            interval is finite and positive.
    Returns:
        (interval [B, h * w] float64, |depth change| per pixel in row-major order,
        well_conditioned [B, h * w] bool).
    """
    batch, height, width = depth.shape
    f64 = torch.float64
    k_ref, e_ref = ref_intrinsics.to(f64), ref_extrinsics.to(f64)
    k_src, e_src = src_intrinsics.to(f64), src_extrinsics.to(f64)
    y, x = torch.meshgrid(
        torch.arange(height, dtype=f64, device=depth.device),
        torch.arange(width, dtype=f64, device=depth.device),
        indexing="ij",
    )
    pixels = torch.stack((x.reshape(-1), y.reshape(-1), torch.ones_like(x).reshape(-1)))  # [3, n]
    pixels = pixels.unsqueeze(0).expand(batch, -1, -1)
    d1 = depth.to(f64).reshape(batch, 1, -1)
    k_ref_inv = torch.linalg.inv(k_ref)
    x1, x1_depth = _project_to_source(_transform(k_ref_inv, pixels * d1), e_ref, k_src, e_src)
    x2, _ = _project_to_source(_transform(k_ref_inv, pixels * (d1 + 1.0)), e_ref, k_src, e_src)

    theta = torch.atan((x2[:, 1] - x1[:, 1]) / (x2[:, 0] - x1[:, 0]))
    step = torch.stack((torch.cos(theta), torch.sin(theta), torch.zeros_like(theta)), dim=1)
    x3 = x1 + step * pixel_interval

    # a * pixel + b * A x3 = depth_src * A x1 with A = K_ref R_ref (K_src R_src)^-1; a is the depth change
    mix = k_ref @ e_ref[:, :3, :3] @ torch.linalg.inv(k_src @ e_src[:, :3, :3])
    target = x1_depth.unsqueeze(1) * _transform(mix, x1)
    ray = _transform(mix, x3)
    if solver == "official":
        det = pixels[:, 1] * ray[:, 2] - ray[:, 1] * pixels[:, 2]
        change = (target[:, 1] * ray[:, 2] - ray[:, 1] * target[:, 2]) / det
    elif solver == "least_squares":
        uu = (pixels * pixels).sum(1)
        uv = (pixels * ray).sum(1)
        vv = (ray * ray).sum(1)
        ut = (pixels * target).sum(1)
        vt = (ray * target).sum(1)
        change = (ut * vv - uv * vt) / (uu * vv - uv * uv)
    else:
        raise ValueError(f"unknown epipolar solver {solver!r}; expected 'least_squares' or 'official'")
    interval = change.abs()
    well_conditioned = torch.isfinite(interval) & (interval > 0) & (x1_depth > 0)
    if min_baseline_angle > 0:
        sine = _baseline_angle_sine(pixels, k_ref_inv, e_ref, e_src)
        well_conditioned &= sine >= math.sin(math.radians(min_baseline_angle))
    return interval, well_conditioned


@torch.no_grad()
def epipolar_depth_interval(
    depth: Tensor,
    ref_intrinsics: Tensor,
    ref_extrinsics: Tensor,
    src_intrinsics: Tensor,
    src_extrinsics: Tensor,
    pixel_interval: float = 1.0,
    solver: EpipolarSolver = "least_squares",
    statistic: IntervalStatistic = "mean",
    min_baseline_angle: float = 5.0,
) -> Tensor:
    """One depth interval per image from the per-pixel intervals of :func:`epipolar_pixel_intervals`.

    Args:
        depth, ref_intrinsics, ref_extrinsics, src_intrinsics, src_extrinsics, pixel_interval, solver:
            as for :func:`epipolar_pixel_intervals`.
        statistic: "mean" over ALL pixels (the released CVP-MVSNet code; pixels near an epipole inside
            the image, as under forward camera motion, dominate it), or "median" over the well-conditioned
            pixels only (those at least ``min_baseline_angle`` degrees from the baseline; robust to any
            camera motion). A "median" image without any well-conditioned pixel (no baseline) gives NaN.
        min_baseline_angle: degrees, used by "median".
    Returns:
        [B] float64, one interval per image.
    """
    if statistic not in ("mean", "median"):
        raise ValueError(f"unknown interval statistic {statistic!r}; expected 'mean' or 'median'")
    interval, well_conditioned = epipolar_pixel_intervals(
        depth,
        ref_intrinsics,
        ref_extrinsics,
        src_intrinsics,
        src_extrinsics,
        pixel_interval,
        solver,
        min_baseline_angle if statistic == "median" else 0.0,
    )
    if statistic == "mean":
        return interval.mean(dim=1)
    return torch.where(well_conditioned, interval, torch.nan).nanmedian(dim=1).values
