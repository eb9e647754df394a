"""Checks of one image or depth file, as sample indexing and loading run them: exists, parses, sound.

Each raises :class:`~mscvp_lit.errors.DataFormatError` naming the file and what is wrong with it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mscvp_lit.errors import DataFormatError
from mscvp_lit.formats import read_image, read_image_size, read_pfm, read_pfm_header

from .transforms import SizeFit

# a source view of another size is refused when fitting it to its reference would crop away more than this
MIN_KEPT_FRACTION = 0.5


def check_depth_values(path: Path, depth: np.ndarray) -> None:
    """Raise :class:`DataFormatError` when a depth map holds NaN, inf or negative values."""
    bad = ~np.isfinite(depth)
    if bad.any():
        raise DataFormatError(path, f"depth map holds {int(bad.sum())} NaN/inf values")
    negative = depth < 0
    if negative.any():
        raise DataFormatError(
            path, f"depth map holds {int(negative.sum())} negative values (min {depth.min()})"
        )


def check_image_file(path: Path, full: bool) -> tuple[int, int]:
    """(height, width) of an image file: decoded when ``full``, else from its header."""
    if not path.is_file():
        raise DataFormatError(path, "image file does not exist")
    if full:
        return read_image(path).shape[:2]
    return read_image_size(path)


def check_depth_file(path: Path, full: bool) -> tuple[int, int]:
    """(height, width) of a one-channel PFM depth map: decoded and its values checked when ``full``, else
    from its header."""
    if not path.is_file():
        raise DataFormatError(path, "depth map does not exist")
    if full:
        depth = read_pfm(path)
        if depth.ndim != 2:
            raise DataFormatError(path, f"depth map must have 1 channel, found {depth.shape[2]}")
        check_depth_values(path, depth)
        return depth.shape
    height, width, channels = read_pfm_header(path)
    if channels != 1:
        raise DataFormatError(path, f"depth map must have 1 channel (Pf), found {channels} (PF)")
    return height, width


def principal_point_problem(
    camera: Path, intrinsic: np.ndarray, size: tuple[int, int], image: Path
) -> DataFormatError | None:
    """The error for a K [3, 3] whose principal point lies outside its (height, width) image, else None."""
    height, width = size
    cx, cy = intrinsic[0, 2], intrinsic[1, 2]
    if 0 < cx < width and 0 < cy < height:
        return None
    return DataFormatError(
        camera,
        f"principal point ({cx:.1f}, {cy:.1f}) lies outside the {width}x{height} image "
        f"{image.name}: K is for a different image size",
        hint="write K for the image's own size (scale its first two rows with the image), "
        "or set data.on_bad_sample=skip",
    )


def source_size_problem(
    source: Path,
    view: int,
    size: tuple[int, int],
    ref_view: int,
    ref_image: Path,
    ref_size: tuple[int, int],
) -> DataFormatError | None:
    """The error for a source view whose (height, width) brought to its reference's would keep less
    than ``MIN_KEPT_FRACTION`` of it (:class:`~mscvp_lit.data.transforms.SizeFit`), else None."""
    if size == ref_size:
        return None
    fit = SizeFit.create(*size, ref_size)
    if fit.kept_fraction >= MIN_KEPT_FRACTION:
        return None
    return DataFormatError(
        source,
        f"source view {view} is {size[1]}x{size[0]}, its reference view {ref_view} "
        f"({ref_image.name}) {ref_size[1]}x{ref_size[0]}: brought to the reference's size it "
        f"would keep only {100 * fit.kept_fraction:.0f} % of its image (the aspect ratios differ)",
        hint="write the scene's views in one orientation and aspect ratio (python -m "
        "mscvp_lit.colmap writes one size per scene), or set data.on_bad_sample=skip to leave "
        "out the samples that mix them",
    )
