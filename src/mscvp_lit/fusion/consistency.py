"""Depth-map fusion by geometric consistency (MVSNet-pytorch / CasMVSNet style).

For every reference view and each of its pair.txt sources: back-project the reference depth, project it
into the source, sample the source depth bilinearly, back-project that point and project it into the
reference. A source *agrees* at a pixel when the reprojection error is below ``reproj_px`` pixels and the
relative depth difference below ``rel_depth``. A pixel is kept when its confidence exceeds
``conf_threshold`` and at least ``min_views`` sources agree; its depth is the mean of the reference depth
and the agreeing reprojected depths, and it is back-projected at the reference pixel with the reference
colour.

Several consistency rules may be given (sequences for ``reproj_px``, ``rel_depth``, ``min_views``): a
pixel is kept when *any* rule holds, and the depth is averaged over the sources that agree under the
strictest rule that holds (this is the dynamic consistency check, see ``presets.py``).

Work is done one reference view at a time (memory: a few ``H x W`` tensors per source), in torch, on the
device the depth maps are on. Called through :func:`mscvp_lit.fusion.fuse` (presets ``cvp``, ``mvsnet``,
``dynamic``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import torch
from torch import Tensor

from mscvp_lit.fusion.inputs import FusionInputs
from mscvp_lit.fusion.rules import as_rules
from mscvp_lit.fusion.settings import MethodSettings, option


def _pixel_grid(height: int, width: int, device: torch.device) -> tuple[Tensor, Tensor]:
    """Pixel-centre coordinates x [H,W], y [H,W] (integer pixel positions, the MVSNet convention)."""
    ys, xs = torch.meshgrid(
        torch.arange(height, device=device, dtype=torch.float32),
        torch.arange(width, device=device, dtype=torch.float32),
        indexing="ij",
    )
    return xs, ys


def _relative_pose(extrinsic_from: Tensor, extrinsic_to: Tensor) -> tuple[Tensor, Tensor]:
    """Rotation [3,3] and translation [3] mapping camera ``from`` coordinates to camera ``to`` (float64)."""
    rel = extrinsic_to.double() @ torch.linalg.inv(extrinsic_from.double())
    return rel[:3, :3], rel[:3, 3]


def _transform(points: Tensor, rotation: Tensor, translation: Tensor) -> Tensor:
    """Apply ``R p + t`` to points [3,N] (float32 result; R, t cast from float64)."""
    return rotation.float() @ points + translation.float()[:, None]


def _pixel_transform(k_from: Tensor, e_from: Tensor, k_to: Tensor, e_to: Tensor) -> tuple[Tensor, Tensor]:
    """M [3,3], t [3] (float32, composed in float64) with ``K_to (R X + t) = M [u d, v d, d] + t'``.

    Maps a pixel (u, v) at depth d of camera ``from`` to homogeneous pixel coordinates of camera ``to``,
    whose third entry is the depth there (intrinsics have the last row [0, 0, 1]).
    """
    rot, trans = _relative_pose(e_from, e_to)
    k_to64 = k_to.double()
    matrix = k_to64 @ rot @ torch.linalg.inv(k_from.double())
    return matrix.float(), (k_to64 @ trans).float()


def _sample_bilinear(image: Tensor, x: Tensor, y: Tensor) -> Tensor:
    """Bilinearly sample ``image`` [H,W] at pixel positions x, y [N] (zeros outside)."""
    height, width = image.shape
    grid = torch.stack([2.0 * x / max(width - 1, 1) - 1.0, 2.0 * y / max(height - 1, 1) - 1.0], dim=-1)
    sampled = torch.nn.functional.grid_sample(
        image[None, None], grid[None, None], mode="bilinear", padding_mode="zeros", align_corners=True
    )
    return sampled.view(-1)


def reproject_source(
    depth_ref: Tensor,
    k_ref: Tensor,
    extrinsic_ref: Tensor,
    depth_src: Tensor,
    k_src: Tensor,
    extrinsic_src: Tensor,
) -> tuple[Tensor, Tensor, Tensor]:
    """Round-trip the reference depth through one source view.

    Args:
        depth_ref: [H,W] reference depth (<= 0 means no depth).
        k_ref, k_src: [3,3] intrinsics (last row [0, 0, 1]). extrinsic_ref, extrinsic_src: [4,4]
            world-to-camera.
        depth_src: [Hs,Ws] source depth.
    Returns:
        reproj_error [H,W] pixels, depth_reprojected [H,W] (depth in the reference camera of the point
        recovered from the source), valid [H,W] bool (projection inside the source, positive depths).
    """
    height, width = depth_ref.shape
    src_h, src_w = depth_src.shape
    xs, ys = _pixel_grid(height, width, depth_ref.device)
    xs, ys, d_ref = xs.reshape(-1), ys.reshape(-1), depth_ref.reshape(-1)
    forward, forward_t = _pixel_transform(k_ref, extrinsic_ref, k_src, extrinsic_src)
    proj = torch.addmm(forward_t[:, None], forward, torch.stack([xs * d_ref, ys * d_ref, d_ref]))
    z_src = proj[2]
    safe_z = torch.where(z_src > 0, z_src, torch.ones_like(z_src))
    x_src, y_src = proj[0] / safe_z, proj[1] / safe_z
    inside = (z_src > 0) & (x_src >= 0) & (x_src <= src_w - 1) & (y_src >= 0) & (y_src <= src_h - 1)
    sampled = _sample_bilinear(depth_src, x_src, y_src)
    # back-project the source pixel at the sampled depth into the reference camera
    backward, backward_t = _pixel_transform(k_src, extrinsic_src, k_ref, extrinsic_ref)
    back = torch.addmm(
        backward_t[:, None], backward, torch.stack([x_src * sampled, y_src * sampled, sampled])
    )
    depth_reprojected = back[2]
    safe_back = torch.where(depth_reprojected > 0, depth_reprojected, torch.ones_like(depth_reprojected))
    error = torch.hypot(back[0] / safe_back - xs, back[1] / safe_back - ys)
    valid = inside & (sampled > 0) & (depth_reprojected > 0) & (d_ref > 0)
    shape = (height, width)
    return error.view(shape), depth_reprojected.view(shape), valid.view(shape)


def consistency_mask(
    depths: Tensor,
    confidences: Tensor,
    intrinsics: Tensor,
    extrinsics: Tensor,
    ref: int,
    sources: Sequence[int],
    conf_threshold: float,
    rules: Sequence[tuple[float, float, int]],
) -> tuple[Tensor, Tensor]:
    """Keep-mask [H,W] bool and fused depth [H,W] of reference view ``ref`` (see module docstring)."""
    depth_ref = depths[ref]
    num_rules = len(rules)
    agree_counts = torch.zeros((num_rules, *depth_ref.shape), dtype=torch.int32, device=depth_ref.device)
    depth_sums = torch.zeros((num_rules, *depth_ref.shape), dtype=torch.float32, device=depth_ref.device)
    for src in sources:
        error, depth_reprojected, valid = reproject_source(
            depth_ref, intrinsics[ref], extrinsics[ref], depths[src], intrinsics[src], extrinsics[src]
        )
        rel = (depth_reprojected - depth_ref).abs() / depth_ref.clamp_min(1e-12)
        for i, (px, rel_max, _) in enumerate(rules):
            agree = valid & (error < px) & (rel < rel_max)
            agree_counts[i] += agree.int()
            depth_sums[i] += torch.where(agree, depth_reprojected, torch.zeros_like(depth_reprojected))
    keep = torch.zeros_like(depth_ref, dtype=torch.bool)
    fused = torch.zeros_like(depth_ref)
    decided = torch.zeros_like(keep)
    # the rules are tried strictest first (they are listed in that order); the first one that holds
    # decides which agreeing depths are averaged
    for i, (_, _, needed) in enumerate(rules):
        holds = (agree_counts[i] >= needed) & ~decided
        fused = torch.where(holds, (depth_ref + depth_sums[i]) / (1 + agree_counts[i]).float(), fused)
        keep |= holds
        decided |= holds
    keep &= (confidences[ref] > conf_threshold) & (depth_ref > 0)
    return keep, fused


def fuse_geometric(
    inputs: FusionInputs, sources: Sequence[Sequence[int]], settings: FusionThresholds
) -> tuple[np.ndarray, np.ndarray]:
    """Fuse checked inputs with the geometric-consistency rule (see the module docstring).

    Args:
        inputs: depths [V,H,W], confidences [V,H,W], intrinsics [V,3,3], extrinsics [V,4,4], images
            [V,H,W,3] uint8 or None (then all points are grey 128).
        sources: per view, the source view indices to check against (the view itself excluded).
        settings: confidence threshold (strictly above) and one rule or rules ordered strictest first.
    Returns:
        points [N,3] float32 world coordinates, colors [N,3] uint8 (numpy).
    """
    depth_t, conf_t, k_t, e_t, image_t = inputs
    num_views, height, width = depth_t.shape
    device = depth_t.device
    conf_threshold = settings.conf_threshold
    rules = as_rules(settings.reproj_px, settings.rel_depth, settings.min_views)
    xs, ys = _pixel_grid(height, width, device)
    all_points: list[np.ndarray] = []
    all_colors: list[np.ndarray] = []
    for ref in range(num_views):
        keep, fused = consistency_mask(depth_t, conf_t, k_t, e_t, ref, sources[ref], conf_threshold, rules)
        if not bool(keep.any()):
            continue
        d = fused[keep]
        pix = torch.stack([xs[keep], ys[keep], torch.ones_like(d)])
        cam = (torch.linalg.inv(k_t[ref]).float() @ pix) * d[None]
        rot, trans = _relative_pose(e_t[ref], torch.eye(4, dtype=torch.float64, device=device))
        world = _transform(cam, rot, trans).T
        all_points.append(world.cpu().numpy().astype(np.float32))
        if image_t is not None:
            all_colors.append(image_t[ref][keep].cpu().numpy())
        else:
            all_colors.append(np.full((d.numel(), 3), 128, dtype=np.uint8))
    if not all_points:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint8)
    return np.concatenate(all_points), np.concatenate(all_colors)


@dataclass(frozen=True)
class FusionThresholds(MethodSettings):
    """Geometric-consistency settings (scalars: one rule; tuples: rules, strictest first)."""

    method: ClassVar[str] = "geometric"
    needs_pairs: ClassVar[bool] = True

    conf_threshold: float = field(metadata=option(float, "override the preset's value"))
    reproj_px: float | tuple[float, ...] = field(metadata=option(float, "override (single rule)"))
    rel_depth: float | tuple[float, ...] = field(metadata=option(float, "override (single rule)"))
    min_views: int | tuple[int, ...] = field(metadata=option(int, "override (single rule)"))

    def __post_init__(self) -> None:
        if not 0 <= self.conf_threshold <= 1:
            raise ValueError(f"fusion: conf_threshold must be in [0, 1], got {self.conf_threshold!r}")
        as_rules(self.reproj_px, self.rel_depth, self.min_views)  # raises on inconsistent rules

    def fuse(self, inputs: FusionInputs, pairs: list[list[int]] | None) -> tuple[np.ndarray, np.ndarray]:
        assert pairs is not None  # needs_pairs: the caller checked
        return fuse_geometric(inputs, pairs, self)
