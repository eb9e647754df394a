"""One image size per scene: every view is brought to the size most views already have.

COLMAP undistorts each camera to its own pinhole image size (the largest rectangle without black
borders), so photos of several cameras come out at several sizes. A view of another size is resized to
the common one (K scaled per axis) or, where its aspect ratio differs by more than
:data:`~mscvp_lit.data.transforms.ASPECT_TOLERANCE`, scaled uniformly to cover it and centre-cropped
(the principal point moves by the crop's offset): :class:`~mscvp_lit.data.transforms.SizeFit`. Both are
exact under the pixel convention of COLMAP and of the written ``cams/``: (0, 0) is the top-left corner of
the top-left pixel, pixel centres lie at integer + 0.5.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import replace
from pathlib import Path

from mscvp_lit.colmap.scene import SparseView
from mscvp_lit.data.transforms import SizeFit
from mscvp_lit.formats import read_image, write_image


def common_size(views: list[SparseView]) -> tuple[int, int]:
    """(height, width) of the most views; a tie goes to the larger area. ``views`` must not be empty."""
    counts = Counter(v.size for v in views)
    return max(counts, key=lambda size: (counts[size], size[0] * size[1]))


def fit_views(views: list[SparseView], size: tuple[int, int], folder: Path) -> tuple[list[SparseView], str]:
    """``views`` at ``size``: those of another size re-encoded into ``folder/{k:08d}.jpg`` with K adjusted.

    Returns the views and a note for the user ("" when every view already had ``size``).
    """
    fitted: list[SparseView] = []
    changed, least_kept = 0, 1.0
    for k, view in enumerate(views):
        if view.size == size:
            fitted.append(view)
            continue
        fit = SizeFit.create(*view.size, size)
        target = folder / f"{k:08d}.jpg"
        write_image(target, fit.image(read_image(view.image)))
        fitted.append(replace(view, image=target, intrinsic=fit.intrinsics(view.intrinsic), size=size))
        changed += 1
        least_kept = min(least_kept, fit.kept_fraction)
    if not changed:
        return fitted, ""
    cropped = f", the most cropped keeps {100 * least_kept:.0f} % of its image" if least_kept < 1 else ""
    return fitted, f"{changed} of {len(views)} views resized to {size[1]}x{size[0]}{cropped}"
