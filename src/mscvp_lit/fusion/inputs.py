"""Checked fusion inputs: per-view depth, confidence, cameras and colours as tensors on one device."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import torch
from torch import Tensor

ArrayLike = Tensor | np.ndarray


class FusionInputs(NamedTuple):
    """depths, confidences [V,H,W] float32; intrinsics [V,3,3], extrinsics [V,4,4] float64
    (world-to-camera); images [V,H,W,3] uint8 RGB or None. All on the depth maps' device."""

    depths: Tensor
    confidences: Tensor
    intrinsics: Tensor
    extrinsics: Tensor
    images: Tensor | None


def _as_tensor(value: ArrayLike, name: str, dtype: torch.dtype, device: torch.device | None = None) -> Tensor:
    if isinstance(value, np.ndarray):
        value = torch.from_numpy(np.ascontiguousarray(value))
    if not isinstance(value, Tensor):
        raise TypeError(f"fuse: `{name}` must be a torch.Tensor or numpy.ndarray, got {type(value).__name__}")
    return value.to(device=device if device is not None else value.device, dtype=dtype)


def _leave_out_nonfinite_views(depths: Tensor, confidences: Tensor) -> tuple[Tensor, Tensor]:
    """Views whose depth or confidence holds NaN or inf are left out (all depths 0, i.e. invalid), with a
    warning naming them; raises ValueError when no view is left."""
    finite = (torch.isfinite(depths) & torch.isfinite(confidences)).flatten(1).all(1)
    if bool(finite.all()):
        return depths, confidences
    bad = torch.nonzero(~finite).flatten().tolist()
    if not bool(finite.any()):
        raise ValueError(
            f"fuse: no usable view: the depths or confidences of every view {bad} contain NaN or inf"
        )
    warnings.warn(
        f"fuse: depths or confidences of view index(es) {bad} contain NaN or inf; those views are left out",
        stacklevel=3,
    )
    keep = finite.view(-1, 1, 1)
    return torch.where(keep, depths, 0.0), torch.where(keep, confidences, 0.0)


def prepare_inputs(
    depths: ArrayLike,
    confidences: ArrayLike,
    intrinsics: ArrayLike,
    extrinsics: ArrayLike,
    images: ArrayLike | None,
) -> FusionInputs:
    """Convert and check shapes and intrinsics' last row, leave out views with NaN or inf depths or
    confidences (a warning; an error when that leaves none); the device follows ``depths``."""
    depth_t = _as_tensor(depths, "depths", torch.float32)
    device = depth_t.device
    conf_t = _as_tensor(confidences, "confidences", torch.float32, device)
    k_t = _as_tensor(intrinsics, "intrinsics", torch.float64, device)
    e_t = _as_tensor(extrinsics, "extrinsics", torch.float64, device)
    if depth_t.ndim != 3:
        raise ValueError(f"fuse: depths must be [V,H,W], got shape {tuple(depth_t.shape)}")
    num_views, height, width = depth_t.shape
    if conf_t.shape != depth_t.shape:
        raise ValueError(
            f"fuse: confidences shape {tuple(conf_t.shape)} != depths shape {tuple(depth_t.shape)}"
        )
    if k_t.shape != (num_views, 3, 3) or e_t.shape != (num_views, 4, 4):
        raise ValueError(
            f"fuse: intrinsics {tuple(k_t.shape)} / extrinsics {tuple(e_t.shape)} do not match V={num_views}"
        )
    last_row = torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64, device=device)
    if not torch.allclose(k_t[:, 2], last_row.expand(num_views, 3)):
        raise ValueError("fuse: intrinsics must have the last row [0, 0, 1]")
    depth_t, conf_t = _leave_out_nonfinite_views(depth_t, conf_t)
    image_t: Tensor | None = None
    if images is not None:
        image_t = _as_tensor(images, "images", torch.uint8, device)
        if image_t.shape != (num_views, height, width, 3):
            raise ValueError(
                f"fuse: images must be [V,H,W,3]={num_views, height, width, 3}, got {tuple(image_t.shape)}"
            )
    return FusionInputs(depth_t, conf_t, k_t, e_t, image_t)


def check_pairs(pairs: Sequence[Sequence[int]], num_views: int) -> list[list[int]]:
    """Per view, its source indices (the view itself dropped); raises on a wrong length or index."""
    if len(pairs) != num_views:
        raise ValueError(f"fuse: pairs has {len(pairs)} entries for {num_views} views")
    result = []
    for ref, sources in enumerate(pairs):
        checked = [int(s) for s in sources if int(s) != ref]
        for s in checked:
            if not 0 <= s < num_views:
                raise ValueError(f"fuse: pairs[{ref}] names source index {s}, outside 0..{num_views - 1}")
        result.append(checked)
    return result
