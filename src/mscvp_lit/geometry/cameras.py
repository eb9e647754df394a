"""Image-pyramid sizes and per-level intrinsics."""

from __future__ import annotations

import math
from typing import Literal

from torch import Tensor

# how K follows a resize: ``scale`` multiplies rows 0-1 by the size ratio (the released code's rule);
# ``pixel_centres`` keeps integer pixel coordinates at pixel centres (the warper's and the renderer's
# convention) through a centre-aligned resize: c' = (c + 0.5) * s - 0.5, f' = f * s
IntrinsicsConvention = Literal["scale", "pixel_centres"]
INTRINSICS_CONVENTIONS: tuple[str, ...] = ("scale", "pixel_centres")


def check_intrinsics_convention(name: str) -> str:
    """``name`` if it names an intrinsics convention, else a ValueError naming the choices."""
    if name not in INTRINSICS_CONVENTIONS:
        raise ValueError(f"intrinsics convention must be one of {list(INTRINSICS_CONVENTIONS)}, got {name!r}")
    return name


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


def level_intrinsics(
    intrinsics: Tensor, input_height: int, level_height: int, convention: str = "scale"
) -> Tensor:
    """Intrinsics of one pyramid level.

    Args:
        intrinsics: [..., 3, 3] K at the input resolution.
        input_height: height of the input image.
        level_height: height of the pyramid level.
        convention: ``scale``: rows 0-1 divided by the height ratio r (no half-pixel shift; the released
            code's rule). ``pixel_centres``: the principal point as the bilinear x0.5 (align_corners
            False) pyramid places the pixel centres, c' = (c + 0.5) / r - 0.5 (c/2 - 0.25 per halving).
    Returns:
        [..., 3, 3] K at the level's resolution.
    """
    check_intrinsics_convention(convention)
    ratio = input_height / level_height
    scaled = intrinsics.clone()
    scaled[..., :2, :] = intrinsics[..., :2, :] / ratio
    if convention == "pixel_centres" and ratio != 1:
        scaled[..., :2, 2] += (0.5 / ratio - 0.5) * intrinsics[..., 2:3, 2]
    return scaled
