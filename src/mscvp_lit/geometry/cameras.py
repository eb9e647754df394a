"""Image-pyramid sizes and per-level intrinsics."""

from __future__ import annotations

import math

from torch import Tensor


def pyramid_sizes(height: int, width: int, num_levels: int) -> list[tuple[int, int]]:
    """Sizes of a bilinear x0.5 image pyramid, finest (the input) first.

    Each level is ``floor(0.5 * size)`` of the previous one, as ``F.interpolate(scale_factor=0.5)``
    produces: 1184x1600 with 6 levels gives 37x50 at the coarsest level.

    Raises:
        ValueError: if ``num_levels < 1`` or a level would be smaller than 2x2 pixels.
    """
    if num_levels < 1:
        raise ValueError(f"num_levels must be >= 1, got {num_levels}")
    sizes = [(height, width)]
    for _ in range(num_levels - 1):
        h, w = sizes[-1]
        sizes.append((math.floor(h * 0.5), math.floor(w * 0.5)))
    h, w = sizes[-1]
    if h < 2 or w < 2:
        raise ValueError(
            f"input {height}x{width} is too small for num_levels={num_levels}: coarsest level would be {h}x{w}"
        )
    return sizes


def level_intrinsics(intrinsics: Tensor, input_height: int, level_height: int) -> Tensor:
    """Intrinsics of one pyramid level: rows 0-1 divided by the height ratio (no half-pixel shift).

    Args:
        intrinsics: [..., 3, 3] K at the input resolution.
        input_height: height of the input image.
        level_height: height of the pyramid level.
    Returns:
        [..., 3, 3] K at the level's resolution.
    """
    ratio = input_height / level_height
    scaled = intrinsics.clone()
    scaled[..., :2, :] = intrinsics[..., :2, :] / ratio
    return scaled
