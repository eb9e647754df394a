"""Geometry from first principles: pyramid sizes, intrinsics, projection, epipolar intervals."""

from __future__ import annotations

import math

import pytest
import torch

from mscvp_lit.geometry import (
    epipolar_depth_interval,
    level_intrinsics,
    pyramid_sizes,
    reference_to_source_projection,
    source_pixel_coordinates,
)


def _rotation(axis: tuple[float, float, float], angle: float) -> torch.Tensor:
    a = torch.tensor(axis, dtype=torch.float64)
    a = a / a.norm()
    k = torch.tensor([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]], dtype=torch.float64)
    return torch.eye(3, dtype=torch.float64) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def _extrinsic(rot: torch.Tensor, centre: torch.Tensor) -> torch.Tensor:
    ext = torch.eye(4, dtype=torch.float64)
    ext[:3, :3] = rot
    ext[:3, 3] = -rot @ centre
    return ext


def _cameras(horizontal: bool = False) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    k = torch.tensor([[120.0, 0, 19.5], [0, 118.0, 15.2], [0, 0, 1]], dtype=torch.float64)
    ref = _extrinsic(_rotation((0.1, 1.0, 0.2), 0.05), torch.tensor([0.0, 0.0, 0.0], dtype=torch.float64))
    if horizontal:
        src = _extrinsic(
            torch.eye(3, dtype=torch.float64), torch.tensor([60.0, 0.0, 0.0], dtype=torch.float64)
        )
        ref = torch.eye(4, dtype=torch.float64)
    else:
        src = _extrinsic(
            _rotation((0.3, -1.0, 0.1), 0.12), torch.tensor([80.0, 25.0, -10.0], dtype=torch.float64)
        )
    return k, ref, k.clone(), src


def _project(k_ref, e_ref, k_src, e_src, x: float, y: float, depth: float) -> torch.Tensor:
    cam = torch.linalg.inv(k_ref) @ torch.tensor([x * depth, y * depth, depth], dtype=torch.float64)
    world = torch.linalg.inv(e_ref) @ torch.cat((cam, torch.ones(1, dtype=torch.float64)))
    pix = k_src @ (e_src @ world)[:3]
    return pix[:2] / pix[2]


def _brute_force_interval(k_ref, e_ref, k_src, e_src, x, y, depth, pixel_interval) -> float:
    """Depth change along the reference ray that moves the projection pixel_interval px along +x of the line."""
    p0 = _project(k_ref, e_ref, k_src, e_src, x, y, depth)
    direction = _project(k_ref, e_ref, k_src, e_src, x, y, depth + 1.0) - p0
    direction = direction / direction.norm()
    sign = 1.0 if direction[0] >= 0 else -1.0  # the epipolar step goes towards +x
    direction = direction * sign

    def moved(change: float) -> float:
        return float((_project(k_ref, e_ref, k_src, e_src, x, y, depth + change) - p0) @ direction)

    lo, hi = 0.0, sign * 1.0
    while abs(moved(hi)) < pixel_interval:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if abs(moved(mid)) < pixel_interval:
            lo = mid
        else:
            hi = mid
    return abs(0.5 * (lo + hi))


def test_pyramid_sizes_follow_bilinear_halving() -> None:
    assert pyramid_sizes(1184, 1600, 6)[-1] == (37, 50)
    assert pyramid_sizes(1184, 1600, 6)[4] == (74, 100)
    assert pyramid_sizes(75, 101, 2) == [(75, 101), (37, 50)]
    with pytest.raises(ValueError, match="too small"):
        pyramid_sizes(16, 16, 5)


def test_level_intrinsics_scale_rows_by_height_ratio() -> None:
    k = torch.tensor([[[200.0, 0.5, 80.0], [0.0, 190.0, 64.0], [0.0, 0.0, 1.0]]])
    scaled = level_intrinsics(k, 128, 32)
    assert torch.allclose(scaled[0, :2], k[0, :2] / 4)
    assert torch.equal(scaled[0, 2], k[0, 2])


def test_projection_at_true_depth_hits_the_source_pixel() -> None:
    k_ref, e_ref, k_src, e_src = _cameras()
    rot, trans = reference_to_source_projection(
        k_ref[None], e_ref[None], k_src[None, None], e_src[None, None]
    )
    hyps = torch.full((1, 1, 6, 7), 300.0, dtype=torch.float64)
    xy = source_pixel_coordinates(rot, trans, hyps, 6, 7, (2, 4))  # rows 2..3
    assert xy.shape == (1, 1, 1, 14, 2)
    expected = _project(k_ref, e_ref, k_src, e_src, 5.0, 3.0, 300.0)
    assert torch.allclose(xy[0, 0, 0, 7 + 5], expected, atol=1e-9)


@pytest.mark.parametrize("pixel_interval", [1.0, 0.5])
def test_epipolar_interval_matches_brute_force(pixel_interval: float) -> None:
    k_ref, e_ref, k_src, e_src = _cameras()
    height, width = 4, 5
    depth = 250.0 + 40.0 * torch.rand(
        1, height, width, dtype=torch.float64, generator=torch.Generator().manual_seed(0)
    )
    brute = [
        _brute_force_interval(k_ref, e_ref, k_src, e_src, x, y, float(depth[0, y, x]), pixel_interval)
        for y in range(height)
        for x in range(width)
    ]
    expected = sum(brute) / len(brute)
    for solver in ("least_squares", "official"):
        got = epipolar_depth_interval(
            depth.float(), k_ref[None], e_ref[None], k_src[None], e_src[None], pixel_interval, solver=solver
        )
        assert got.dtype == torch.float64 and got.shape == (1,)
        # depth passes through float32: a relative 1e-7 perturbation of the depths
        assert got.item() == pytest.approx(expected, rel=1e-5), solver


def test_epipolar_interval_horizontal_baseline_and_batch() -> None:
    k_ref, e_ref, k_src, e_src = _cameras(horizontal=True)
    depth = torch.full((1, 3, 4), 400.0, dtype=torch.float64)
    brute = _brute_force_interval(k_ref, e_ref, k_src, e_src, 1.0, 1.0, 400.0, 1.0)
    got = epipolar_depth_interval(depth, k_ref[None], e_ref[None], k_src[None], e_src[None])
    assert got.item() == pytest.approx(brute, rel=1e-6)
    # a batch of two images computes one value per image, equal to the single-image results
    k2, r2, ks2, s2 = _cameras()
    both = epipolar_depth_interval(
        torch.cat((depth, depth)),
        torch.stack((k_ref, k2)),
        torch.stack((e_ref, r2)),
        torch.stack((k_src, ks2)),
        torch.stack((e_src, s2)),
    )
    single = epipolar_depth_interval(depth, k2[None], r2[None], ks2[None], s2[None])
    assert both[0].item() == pytest.approx(got.item()) and both[1].item() == pytest.approx(single.item())


def test_epipolar_unknown_solver() -> None:
    k_ref, e_ref, k_src, e_src = _cameras()
    with pytest.raises(ValueError, match="unknown epipolar solver 'svd'"):
        epipolar_depth_interval(
            torch.ones(1, 2, 2), k_ref[None], e_ref[None], k_src[None], e_src[None], solver="svd"
        )  # type: ignore[arg-type]
