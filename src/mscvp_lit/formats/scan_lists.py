"""Scan lists: one scan name per line."""

from __future__ import annotations

import os
from pathlib import Path

from mscvp_lit.errors import DataFormatError
from mscvp_lit.formats.atomic import atomic_open


def read_scan_list(path: str | os.PathLike[str]) -> list[str]:
    """One scan name per non-empty line (surrounding whitespace stripped)."""
    path = Path(path)
    try:
        names = [line.strip() for line in path.read_text().splitlines() if line.strip()]
    except (OSError, UnicodeDecodeError) as err:
        raise DataFormatError(path, f"cannot read scan list ({err})") from err
    if not names:
        raise DataFormatError(path, "scan list is empty")
    return names


def write_scan_list(path: str | os.PathLike[str], names: list[str]) -> None:
    """Write one scan name per line, atomically."""
    with atomic_open(path, "w") as handle:
        handle.write("".join(f"{name}\n" for name in names))
