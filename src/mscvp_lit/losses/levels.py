"""Per-level bookkeeping shared by the loss recipes: ground truth at each level's size, level weights,
and which levels carry adaptive-unimodal-filtering (AUF) outputs."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import torch
import torch.nn.functional as F
from torch import Tensor

from mscvp_lit.types import LevelOutput


def nearest_indices(source_size: int, target_size: int, device: torch.device) -> Tensor:
    """Source index of every target index for nearest resampling: ``floor(i * source / target)``.

    Integer arithmetic, so an exact halving picks every second element starting at 0.
    """
    if source_size <= 0 or target_size <= 0:
        raise ValueError(f"sizes must be positive, got source {source_size} and target {target_size}")
    return torch.arange(target_size, device=device) * source_size // target_size


# how the ground truth reaches each level's size: nearest samples (the default of the paper recipe) or
# the released training rule (PIL bicubic resize of the depth map with holes at 0, keep what is > 0)
GtPyramid = Literal["nearest", "bicubic"]
GT_PYRAMIDS: tuple[str, ...] = ("nearest", "bicubic")


def check_gt_pyramid(mode: str) -> str:
    """``mode`` if it names a ground-truth pyramid rule, else a ValueError naming the choices."""
    if mode not in GT_PYRAMIDS:
        raise ValueError(f"gt_pyramid must be one of {list(GT_PYRAMIDS)}, got {mode!r}")
    return mode


def downsample_gt(
    depth_gt: Tensor, mask: Tensor, size: tuple[int, int], mode: str = "nearest"
) -> tuple[Tensor, Tensor]:
    """The ground truth at one level's exact size.

    Args:
        depth_gt: [B,H,W] depth (0 or anything where invalid).
        mask:     [B,H,W] bool validity.
        size:     (h, w) of the level.
        mode:     ``nearest``: pixel (y, x) is taken from (floor(y H / h), floor(x W / w)), the
            ``F.interpolate(mode="nearest")`` convention (for H = h * 2**i this is
            ``depth_gt[:, ::2**i, ::2**i]``), so depths are never mixed across edges and the mask follows
            the samples. ``bicubic``: the released CVP-MVSNet / MSCVP-MVSNet training rule: the depth map
            with its invalid pixels set to 0 is resized with PIL's bicubic filter (antialiased, a = -0.5:
            ``F.interpolate(mode="bicubic", antialias=True)`` computes the same up to float rounding), and
            a pixel is valid where the result is > 0. Next to a hole the result mixes the hole's zeros
            and the surface into a positive depth that is kept (targets tens to hundreds of mm off).

    Returns:
        depth [B,h,w] and mask [B,h,w]. The input level (h, w) = (H, W) is returned as given.
    """
    if depth_gt.dim() != 3:
        raise ValueError(f"depth_gt must be [B,H,W], got shape {tuple(depth_gt.shape)}")
    if mask.shape != depth_gt.shape:
        raise ValueError(f"mask {tuple(mask.shape)} and depth_gt {tuple(depth_gt.shape)} differ in shape")
    check_gt_pyramid(mode)
    height, width = int(size[0]), int(size[1])
    if (height, width) == tuple(depth_gt.shape[-2:]):
        return depth_gt, mask
    if mode == "bicubic":
        holes_zero = torch.where(mask, depth_gt, torch.zeros_like(depth_gt))
        work = holes_zero.to(torch.promote_types(depth_gt.dtype, torch.float32))
        resized = F.interpolate(
            work[:, None], size=(height, width), mode="bicubic", align_corners=False, antialias=True
        )[:, 0].to(depth_gt.dtype)
        return resized, resized > 0
    rows = nearest_indices(depth_gt.shape[1], height, depth_gt.device)
    cols = nearest_indices(depth_gt.shape[2], width, depth_gt.device)
    depth = depth_gt.index_select(1, rows).index_select(2, cols)
    valid = mask.index_select(1, rows).index_select(2, cols)
    return depth, valid


def resolve_level_weights(weights: Sequence[float] | None, num_levels: int) -> list[float]:
    """Per-level weights, COARSEST level first (stage order, as the paper writes omega), for an output
    with ``num_levels`` levels.

    ``None`` gives 1.0 for every level. Otherwise there must be exactly one weight per level: a list of
    another length is an error, never cut or extended (which weight belongs to which level would be a
    guess).
    """
    if num_levels < 1:
        raise ValueError(f"the network output has no levels (num_levels = {num_levels})")
    if weights is None:
        return [1.0] * num_levels
    resolved = [float(w) for w in weights]
    if len(resolved) != num_levels:
        raise ValueError(
            f"model.loss.level_weights has {len(resolved)} entries {resolved} but model.net.num_levels "
            f"trains {num_levels} levels: give one weight per level, coarsest first (the paper's omega = "
            "[0.5, 1.0, 2.0] for 3 levels), null for 1.0 each, or pick a level reading "
            "(protocol/levels=released or protocol/levels=resolution_labels)"
        )
    return resolved


def has_auf(level: LevelOutput, index: int) -> bool:
    """True when ``level`` carries both AUF outputs; a level with only one of them is an error."""
    present = ("auf_confidence" in level, "auf_sigma" in level)
    if present[0] != present[1]:
        raise ValueError(
            f"level {index} has {'auf_confidence' if present[0] else 'auf_sigma'} but not "
            f"{'auf_sigma' if present[0] else 'auf_confidence'}: an AUF level needs both"
        )
    return present[0]


def check_level(level: LevelOutput, index: int) -> None:
    """Validate the shapes of one level's outputs (depth [B,h,w]; hypotheses/prob/logits [B,D,h,w];
    AUF maps [B,h,w])."""
    depth = level["depth"]
    if depth.dim() != 3:
        raise ValueError(f"level {index}: depth must be [B,h,w], got shape {tuple(depth.shape)}")
    for key in ("hypotheses", "prob", "logits"):
        tensor: Tensor | None = level.get(key)  # type: ignore[assignment]
        if tensor is not None and (tensor.dim() != 4 or tensor.shape[:1] + tensor.shape[2:] != depth.shape):
            raise ValueError(
                f"level {index}: {key} must be [B,D,h,w] with [B,h,w] = {tuple(depth.shape)}, "
                f"got shape {tuple(tensor.shape)}"
            )
    for key in ("auf_confidence", "auf_sigma"):
        tensor = level.get(key)  # type: ignore[assignment]
        if tensor is not None and tensor.shape != depth.shape:
            raise ValueError(
                f"level {index}: {key} must be [B,h,w] = {tuple(depth.shape)}, got shape {tuple(tensor.shape)}"
            )
