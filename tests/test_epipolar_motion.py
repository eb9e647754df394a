"""DHS3 under forward camera motion (an epipole inside the image): an analytic pair and a real hand-held
HoloLens pair. The default interval is the median over well-conditioned pixels and the band stays
inside the depth range; the released statistic (mean over all pixels, unclamped band) does not."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch

from mscvp_lit.formats import read_cam_file, read_pfm
from mscvp_lit.geometry.epipolar import epipolar_depth_interval, epipolar_pixel_intervals
from mscvp_lit.models.components import EpipolarHypotheses, LevelContext
from mscvp_lit.types import LevelOutput

F64 = torch.float64


def _forward_pair(
    focal: float, cx: float, cy: float, baseline: float
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """K [3, 3], reference (identity) and source extrinsics [4, 4]: the source moved ``baseline`` along
    the optical axis, same orientation, so the epipole is the principal point."""
    k = torch.tensor([[focal, 0.0, cx], [0.0, focal, cy], [0.0, 0.0, 1.0]], dtype=F64)
    src = torch.eye(4, dtype=F64)
    src[2, 3] = -baseline
    return k, torch.eye(4, dtype=F64), src


def _analytic_forward_intervals(
    height: int, width: int, focal: float, cx: float, cy: float, baseline: float, depth: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-pixel interval [h * w] and ray-to-baseline angle [h * w] (degrees) for ``_forward_pair``.

    A point at depth d on the ray with normalised radius rho projects at radius r = f rho d / (d - b) in
    the source, on the radial epipolar line. The 1-pixel step towards +x moves it outwards right of
    the epipole (r + 1) and inwards left of it (r - 1); r' = f rho d' / (d' - b) gives
    d' = s b / (s - 1) with s = r' / (f rho) (the line intersection, behind the camera when s < 1).
    """
    y, x = torch.meshgrid(torch.arange(height, dtype=F64), torch.arange(width, dtype=F64), indexing="ij")
    rho = torch.hypot((x - cx) / focal, (y - cy) / focal).reshape(-1)
    sign = torch.where(x > cx, 1.0, -1.0).reshape(-1)
    radius = focal * rho * depth / (depth - baseline)
    s = (radius + sign) / (focal * rho)
    moved = s * baseline / (s - 1.0)
    return (moved - depth).abs(), torch.rad2deg(torch.atan(rho))


def test_forward_motion_analytic_interval_and_band() -> None:
    height, width, focal, cx, cy, baseline, depth = 48, 64, 60.0, 31.75, 23.75, 100.0, 500.0
    k, ref, src = _forward_pair(focal, cx, cy, baseline)
    depth_map = torch.full((1, height, width), depth, dtype=F64)
    expected, angle = _analytic_forward_intervals(height, width, focal, cx, cy, baseline, depth)
    got, well = epipolar_pixel_intervals(
        depth_map, k[None], ref[None], k[None], src[None], min_baseline_angle=5.0
    )
    assert torch.allclose(got[0], expected, rtol=1e-6)
    assert torch.equal(well[0], angle >= 5.0)
    assert 0.9 < well.double().mean() < 1.0  # only the pixels near the epipole are excluded

    robust = epipolar_depth_interval(depth_map, k[None], ref[None], k[None], src[None], statistic="median")
    assert robust.item() == pytest.approx(expected[angle >= 5.0].median().item(), rel=1e-9)
    mean = epipolar_depth_interval(depth_map, k[None], ref[None], k[None], src[None], statistic="mean")
    assert mean.item() > 2 * robust.item()  # the near-epipole pixels dominate the released statistic

    ctx = LevelContext(
        stage=2,
        size=(height, width),
        depth_min=torch.tensor([100.0], dtype=F64),
        depth_max=torch.tensor([900.0], dtype=F64),
        previous=None,
        ref_intrinsics=k[None].float(),
        ref_extrinsics=ref[None].float(),
        src_intrinsics=k[None, None].float(),
        src_extrinsics=src[None, None].float(),
    )
    flat = torch.full((1, height // 2, width // 2), depth)
    ctx.previous = LevelOutput(
        depth=flat, hypotheses=flat[:, None], prob=torch.ones_like(flat[:, None]), logits=flat[:, None]
    )
    band = EpipolarHypotheses(8).eval()(ctx)
    steps = band[:, 1:] - band[:, :-1]
    assert torch.allclose(steps, torch.tensor(robust.item(), dtype=torch.float32), rtol=1e-4)
    assert torch.allclose(band[:, 4], flat.new_tensor(depth))
    released = EpipolarHypotheses(8, interval_statistic="mean", keep_valid=False).eval()(ctx)
    assert released.min() < 0.0  # the released band reaches negative depths; the default stays in range
    assert band.min() >= 100.0 and band.max() <= 900.0


HOLOLENS = "data/hololens_mini/hololens000"
# view 0 and its best source 3: the camera moves 91 mm, 14 degrees off its optical axis, so the
# epipole lies inside the image (at about (182, 39) of 384 x 256)
REF, SRC = 0, 3


def _hololens_level(shared_dir: Path, scale: float) -> tuple[torch.Tensor, ...]:
    scan = shared_dir / HOLOLENS
    cams = [read_cam_file(scan / "cams" / f"{v:08d}_cam.txt") for v in (REF, SRC)]
    ks = []
    for cam in cams:
        k = torch.tensor(cam.intrinsic, dtype=F64)
        k[:2] *= scale
        ks.append(k)
    step = round(1 / scale)
    gt = read_pfm(scan / "rendered_depth_maps" / f"{REF:08d}.pfm")[::step, ::step]
    filled = np.where(gt > 0, gt, np.median(gt[gt > 0]))
    exts = [torch.tensor(cam.extrinsic, dtype=F64) for cam in cams]
    depth_range = torch.tensor(cams[0].depth_range(), dtype=F64)
    return ks[0], exts[0], ks[1], exts[1], torch.tensor(filled, dtype=F64)[None], depth_range


def _project(k_ref, e_ref, k_src, e_src, depth: torch.Tensor) -> torch.Tensor:
    """Source pixels [n, 2] of every reference pixel of ``depth`` [h, w]."""
    height, width = depth.shape
    y, x = torch.meshgrid(torch.arange(height, dtype=F64), torch.arange(width, dtype=F64), indexing="ij")
    pixels = torch.stack((x.reshape(-1), y.reshape(-1), torch.ones(height * width, dtype=F64)))
    cam = torch.linalg.inv(k_ref) @ (pixels * depth.reshape(1, -1))
    world = torch.linalg.inv(e_ref) @ torch.cat((cam, torch.ones_like(cam[:1])))
    proj = k_src @ (e_src @ world)[:3]
    return (proj[:2] / proj[2:]).T


def test_hololens_forward_motion_pair(shared_dir: Path) -> None:
    k_ref, e_ref, k_src, e_src, depth, depth_range = _hololens_level(shared_dir, 0.5)  # 192 x 128
    height, width = depth.shape[-2:]
    # the source camera centre projects inside the reference image: an epipole in view
    centre = -e_src[:3, :3].T @ e_src[:3, 3]
    epipole = k_ref @ (e_ref[:3, :3] @ centre + e_ref[:3, 3])
    ex, ey = (epipole[:2] / epipole[2]).tolist()
    assert 0 <= ex < width and 0 <= ey < height

    args = (depth, k_ref[None], e_ref[None], k_src[None], e_src[None])
    _, well = epipolar_pixel_intervals(*args, min_baseline_angle=5.0)
    robust = epipolar_depth_interval(*args, statistic="median").item()
    mean = epipolar_depth_interval(*args, statistic="mean").item()
    # the interval is what it says: it moves the typical well-conditioned pixel by one source pixel
    start = _project(k_ref, e_ref, k_src, e_src, depth[0])
    for delta, low, high in ((robust, 0.8, 1.25), (mean, 2.5, math.inf)):
        moved = _project(k_ref, e_ref, k_src, e_src, depth[0] + delta)
        shift = (moved - start).norm(dim=1)[well[0]].median().item()
        assert low < shift < high, (delta, shift)

    ctx = LevelContext(
        stage=2,
        size=(height, width),
        depth_min=depth_range[:1],
        depth_max=depth_range[1:],
        previous=None,
        ref_intrinsics=k_ref[None].float(),
        ref_extrinsics=e_ref[None].float(),
        src_intrinsics=k_src[None, None].float(),
        src_extrinsics=e_src[None, None].float(),
    )
    coarse = torch.nn.functional.interpolate(depth[None].float(), scale_factor=0.5, mode="nearest")[0]
    ctx.previous = LevelOutput(
        depth=coarse,
        hypotheses=coarse[:, None],
        prob=torch.ones_like(coarse[:, None]),
        logits=coarse[:, None],
    )
    dmin, dmax = depth_range.tolist()
    band = EpipolarHypotheses(8).eval()(ctx)
    assert band.min() >= dmin - 1e-3 and band.max() <= dmax + 1e-2
    released = EpipolarHypotheses(8, solver="official").eval()(ctx)
    assert released.min() < 0  # the released band reaches negative depths on this pair
