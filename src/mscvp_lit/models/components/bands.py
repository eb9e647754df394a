"""Splitting rows into bands of equal size for banded inference."""

from __future__ import annotations

import math


def balanced_band_rows(height: int, max_rows: int, multiple: int = 1) -> int:
    """Rows per band when ``height`` rows are cut into as few bands of at most ``max_rows`` as possible.

    The bands are made as equal as ``multiple`` allows (a band of 256 + 256 rows rather than 409 + 103),
    so the largest band, which sets the peak memory, is as small as that band count permits.

    Args:
        height: rows to cover; max_rows: the largest band allowed (>= ``multiple``);
        multiple: band sizes are rounded up to a multiple of this (e.g. 2 for stride-2 layers).
    Returns:
        rows per band (the last band may be shorter), at most ``max(max_rows, multiple)``.
    """
    max_rows = max(max_rows // multiple * multiple, multiple)
    bands = math.ceil(height / max_rows)
    return min(max_rows, math.ceil(math.ceil(height / bands) / multiple) * multiple)
