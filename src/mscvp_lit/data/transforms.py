"""Resize and crop of one view that keep its intrinsics consistent with the pixels.

Resize to (H', W') scales K rows 0-1 by (W'/W, H'/H): ``K' = diag(sx, sy, 1) K`` (``intrinsics="scale"``,
the released loaders' rule). The cv2 resampling is centre-aligned, so with integer pixel coordinates at
pixel centres (the warper's convention) the exact K also moves the principal point, c' = s (c + 0.5) - 0.5:
for the nearest x2 upsampling of the DTU training set 2c + 0.5, half a pixel from 2c
(``intrinsics="pixel_centres"``).
A crop with top-left corner (x0, y0) subtracts (x0, y0) from the principal point; a top-left crop leaves
K unchanged. Depth maps are resized by nearest neighbour, so depths are never blended across edges.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np

from mscvp_lit.geometry.cameras import check_intrinsics_convention

CropMode = Literal["top_left", "center"]

INTERPOLATIONS = {
    "nearest": cv2.INTER_NEAREST_EXACT,
    "linear": cv2.INTER_LINEAR,
    "area": cv2.INTER_AREA,
    "cubic": cv2.INTER_CUBIC,
}


def _size(value: object, name: str) -> tuple[int, int] | None:
    if value is None:
        return None
    try:
        height, width = (int(v) for v in value)  # type: ignore[attr-defined]
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} must be [height, width] or null, got {value!r}") from err
    if height <= 0 or width <= 0:
        raise ValueError(f"{name} must be positive, got {value!r}")
    return height, width


@dataclass(frozen=True)
class ViewTransform:
    """Resize every view to ``resize`` (H, W), then crop it to ``crop`` (H, W); either may be None."""

    resize: tuple[int, int] | None = None
    crop: tuple[int, int] | None = None
    crop_mode: CropMode = "top_left"
    interpolation: str = "linear"
    intrinsics_convention: str = "scale"

    @classmethod
    def create(
        cls,
        resize: object = None,
        crop: object = None,
        crop_mode: str = "top_left",
        interpolation: str = "linear",
        intrinsics_convention: str = "scale",
    ) -> ViewTransform:
        """Build from config values (lists or None), validating them."""
        check_intrinsics_convention(intrinsics_convention)
        if crop_mode not in ("top_left", "center"):
            raise ValueError(f"crop_mode must be 'top_left' or 'center', got {crop_mode!r}")
        if interpolation not in INTERPOLATIONS:
            raise ValueError(f"interpolation must be one of {sorted(INTERPOLATIONS)}, got {interpolation!r}")
        return cls(
            _size(resize, "resize"),
            _size(crop, "crop"),
            crop_mode,  # type: ignore[arg-type]
            interpolation,
            intrinsics_convention,
        )

    def output_size(self, height: int, width: int) -> tuple[int, int]:
        """Size after the transform of an input of (height, width); ValueError when the crop does not fit."""
        size = self.resize or (height, width)
        if self.crop is None:
            return size
        if self.crop[0] > size[0] or self.crop[1] > size[1]:
            raise ValueError(
                f"crop {self.crop[0]}x{self.crop[1]} (HxW) is larger than the image {size[0]}x{size[1]}"
            )
        return self.crop

    def _crop_origin(self, height: int, width: int) -> tuple[int, int]:
        """(y0, x0) of the crop in the resized image."""
        if self.crop is None or self.crop_mode == "top_left":
            return 0, 0
        return (height - self.crop[0]) // 2, (width - self.crop[1]) // 2

    def intrinsics(self, intrinsic: np.ndarray, height: int, width: int) -> np.ndarray:
        """K [3, 3] of an input of (height, width) after the transform."""
        k = np.array(intrinsic, dtype=np.float64, copy=True)
        if self.resize is not None:
            sx, sy = self.resize[1] / width, self.resize[0] / height
            k[0] *= sx
            k[1] *= sy
            if self.intrinsics_convention == "pixel_centres":
                k[0, 2] += 0.5 * (sx - 1) * k[2, 2]
                k[1, 2] += 0.5 * (sy - 1) * k[2, 2]
            height, width = self.resize
        y0, x0 = self._crop_origin(height, width)
        k[0, 2] -= x0
        k[1, 2] -= y0
        return k

    def _apply(self, array: np.ndarray, interpolation: int) -> np.ndarray:
        height, width = array.shape[:2]
        self.output_size(height, width)
        if self.resize is not None and self.resize != (height, width):
            array = cv2.resize(array, (self.resize[1], self.resize[0]), interpolation=interpolation)
            height, width = self.resize
        if self.crop is not None:
            y0, x0 = self._crop_origin(height, width)
            array = array[y0 : y0 + self.crop[0], x0 : x0 + self.crop[1]]
        return np.ascontiguousarray(array)

    def image(self, image: np.ndarray) -> np.ndarray:
        """[H, W, 3] -> [H', W', 3] with the configured interpolation."""
        return self._apply(image, INTERPOLATIONS[self.interpolation])

    def depth(self, depth: np.ndarray) -> np.ndarray:
        """[H, W] -> [H', W'] by nearest neighbour (centre-aligned)."""
        return self._apply(depth, cv2.INTER_NEAREST_EXACT)


# a source view whose aspect ratio is within this of the target's is resized to it directly (K scaled per
# axis); otherwise it is scaled uniformly to cover the target and centre-cropped
ASPECT_TOLERANCE = 0.02


@dataclass(frozen=True)
class SizeFit:
    """How a (height, width) view is brought to ``size``: resize to ``resized`` (H, W), then crop at
    ``origin`` (y0, x0). Under the corner convention (pixel centres at i + 0.5) K changes exactly:
    ``K' = diag(sx, sy, 1) K`` with ``sx = W'/W, sy = H'/H``, then ``(cx, cy) -= (x0, y0)``."""

    source: tuple[int, int]
    resized: tuple[int, int]
    origin: tuple[int, int]
    size: tuple[int, int]

    @classmethod
    def create(cls, height: int, width: int, size: tuple[int, int]) -> SizeFit:
        """The resize (+ centre crop when the aspect ratios differ) taking (height, width) to ``size``."""
        target_h, target_w = size
        if abs((width / height) / (target_w / target_h) - 1) <= ASPECT_TOLERANCE:
            return cls((height, width), (target_h, target_w), (0, 0), (target_h, target_w))
        scale = max(target_h / height, target_w / width)
        resized = (max(target_h, round(scale * height)), max(target_w, round(scale * width)))
        origin = ((resized[0] - target_h) // 2, (resized[1] - target_w) // 2)
        return cls((height, width), resized, origin, (target_h, target_w))

    @property
    def kept_fraction(self) -> float:
        """Fraction of the source's area that survives the crop."""
        return (self.size[0] * self.size[1]) / (self.resized[0] * self.resized[1])

    def intrinsics(self, intrinsic: np.ndarray) -> np.ndarray:
        """K [3, 3] of the source -> K at ``size``."""
        k = np.array(intrinsic, dtype=np.float64, copy=True)
        k[0] *= self.resized[1] / self.source[1]
        k[1] *= self.resized[0] / self.source[0]
        k[0, 2] -= self.origin[1]
        k[1, 2] -= self.origin[0]
        return k

    def image(self, image: np.ndarray) -> np.ndarray:
        """[H, W, C] -> [size, C]: bilinear, or area resampling when shrinking by more than 2 (against
        aliasing). Both are centre-aligned; bilinear reproduces a linear ramp exactly, cv2's area
        resampling at a non-integer factor is off by up to ~0.1 px."""
        if image.shape[:2] != self.source:
            raise ValueError(
                f"image is {image.shape[1]}x{image.shape[0]}, expected {self.source[1]}x{self.source[0]}"
            )
        if self.resized != self.source:
            shrink = min(self.source[0] / self.resized[0], self.source[1] / self.resized[1])
            interpolation = cv2.INTER_AREA if shrink > 2 else cv2.INTER_LINEAR
            image = cv2.resize(image, (self.resized[1], self.resized[0]), interpolation=interpolation)
        y0, x0 = self.origin
        return np.ascontiguousarray(image[y0 : y0 + self.size[0], x0 : x0 + self.size[1]])
