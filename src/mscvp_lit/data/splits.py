"""The standard DTU scan split used by MVSNet, CVP-MVSNet and MSCVP-MVSNet (scan numbers)."""

from __future__ import annotations

DTU_TRAIN_SCANS: tuple[int, ...] = (
    2, 6, 7, 8, 14, 16, 18, 19, 20, 22, 30, 31, 36, 39, 41, 42, 44, 45, 46, 47,
    50, 51, 52, 53, 55, 57, 58, 60, 61, 63, 64, 65, 68, 69, 70, 71, 72, 74, 76, 83,
    84, 85, 87, 88, 89, 90, 91, 92, 93, 94, 95, 96, 97, 98, 99, 100, 101, 102, 103, 104,
    105, 107, 108, 109, 111, 112, 113, 115, 116, 119, 120, 121, 122, 123, 124, 125, 126, 127, 128,
)  # fmt: skip
"""The 79 training scans."""

DTU_VAL_SCANS: tuple[int, ...] = (3, 5, 17, 21, 28, 35, 37, 38, 40, 43, 56, 59, 66, 67, 82, 86, 106, 117)
"""The 18 validation scans."""

DTU_TEST_SCANS: tuple[int, ...] = (
    1,
    4,
    9,
    10,
    11,
    12,
    13,
    15,
    23,
    24,
    29,
    32,
    33,
    34,
    48,
    49,
    62,
    75,
    77,
    110,
    114,
    118,
)
"""The 22 evaluation scans."""


def dtu_scan_name(scan: int | str) -> str:
    """DTU scan number -> name: ``24 -> "scan24"``; a name is returned unchanged."""
    if isinstance(scan, int):
        return f"scan{scan}"
    text = str(scan)
    return f"scan{int(text)}" if text.isdigit() else text
