"""PFM depth/confidence maps: read (validated), read the header only, write (atomically)."""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from mscvp_lit.errors import DataFormatError
from mscvp_lit.formats.atomic import write_bytes_atomic


def read_pfm(path: str | os.PathLike[str]) -> np.ndarray:
    """Read a PFM file.

    Returns float32 ``[H, W]`` (``Pf``) or ``[H, W, 3]`` (``PF``), rows top to bottom (PFM stores them
    bottom to top). Both byte orders are read (negative scale = little endian).
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise DataFormatError(path, f"cannot read PFM file ({err.strerror or err})") from err
    channels, width, height, little_endian, offset = _parse_pfm_header(path, raw)
    expected = width * height * channels * 4
    payload = raw[offset:]
    if len(payload) < expected:
        raise DataFormatError(
            path,
            f"truncated PFM: {len(payload)} data bytes, expected {expected} ({width}x{height}x{channels})",
        )
    dtype = np.dtype("<f4" if little_endian else ">f4")
    data = np.frombuffer(payload, dtype=dtype, count=width * height * channels)
    shape = (height, width, 3) if channels == 3 else (height, width)
    return np.ascontiguousarray(np.flipud(data.reshape(shape)).astype(np.float32))


def read_pfm_header(path: str | os.PathLike[str]) -> tuple[int, int, int]:
    """Read only a PFM header and check the file size: returns ``(height, width, channels)``."""
    path = Path(path)
    try:
        size = path.stat().st_size
        with path.open("rb") as handle:
            head = handle.read(256)
    except OSError as err:
        raise DataFormatError(path, f"cannot read PFM file ({err.strerror or err})") from err
    channels, width, height, _, offset = _parse_pfm_header(path, head)
    expected = width * height * channels * 4
    if size - offset < expected:
        raise DataFormatError(
            path,
            f"truncated PFM: {size - offset} data bytes, expected {expected} ({width}x{height}x{channels})",
        )
    return height, width, channels


def _parse_pfm_header(path: Path, raw: bytes) -> tuple[int, int, int, bool, int]:
    """Parse the three header lines; returns (channels, width, height, little_endian, data offset)."""
    lines: list[bytes] = []
    offset = 0
    # The header is three whitespace-terminated fields lines; tolerate "W H" on one line (standard).
    for _ in range(3):
        end = raw.find(b"\n", offset)
        if end < 0:
            raise DataFormatError(path, "truncated PFM header", line=len(lines) + 1)
        lines.append(raw[offset:end].strip())
        offset = end + 1
    magic, dims, scale_text = lines
    if magic == b"PF":
        channels = 3
    elif magic == b"Pf":
        channels = 1
    else:
        raise DataFormatError(path, f"not a PFM file (header {magic[:16]!r}, expected 'PF' or 'Pf')", line=1)
    match = re.fullmatch(rb"(\d+)\s+(\d+)", dims)
    if match is None:
        raise DataFormatError(path, f"bad PFM size line {dims[:32]!r}, expected 'W H'", line=2)
    width, height = int(match.group(1)), int(match.group(2))
    if width <= 0 or height <= 0:
        raise DataFormatError(path, f"bad PFM size {width}x{height}", line=2)
    try:
        scale = float(scale_text)
    except ValueError as err:
        raise DataFormatError(path, f"bad PFM scale {scale_text[:32]!r}", line=3) from err
    if scale == 0.0 or not math.isfinite(scale):
        raise DataFormatError(path, f"bad PFM scale {scale}", line=3)
    return channels, width, height, scale < 0, offset


def write_pfm(path: str | os.PathLike[str], data: np.ndarray, little_endian: bool = True) -> None:
    """Write ``[H, W]`` or ``[H, W, 3]`` float data as PFM (rows stored bottom to top), atomically."""
    array = np.asarray(data, dtype=np.float32)
    if array.ndim == 2:
        magic = b"Pf"
    elif array.ndim == 3 and array.shape[2] == 3:
        magic = b"PF"
    else:
        raise ValueError(f"{path}: PFM data must be [H, W] or [H, W, 3], got shape {array.shape}")
    height, width = array.shape[:2]
    scale = -1.0 if little_endian else 1.0
    body = np.flipud(array).astype("<f4" if little_endian else ">f4").tobytes()
    header = magic + b"\n" + f"{width} {height}\n{scale}\n".encode()
    write_bytes_atomic(path, header + body)
