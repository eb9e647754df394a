"""Images: read as RGB float, write PNG/JPEG atomically, and the size of a PNG or JPEG from its header."""

from __future__ import annotations

import os
import struct
from pathlib import Path
from typing import IO

import cv2
import numpy as np

from mscvp_lit.errors import DataFormatError
from mscvp_lit.formats.atomic import write_bytes_atomic


def read_image(path: str | os.PathLike[str]) -> np.ndarray:
    """Read an image as RGB float32 ``[H, W, 3]`` in [0, 1] (grey images are replicated to 3 channels)."""
    path = Path(path)
    if not path.is_file():
        raise DataFormatError(path, "image file does not exist")
    buffer = np.fromfile(str(path), dtype=np.uint8)
    image = cv2.imdecode(buffer, cv2.IMREAD_UNCHANGED) if buffer.size else None
    if image is None:
        raise DataFormatError(path, "cannot decode image (corrupt or not an image)")
    if image.ndim == 2:
        image = np.repeat(image[:, :, None], 3, axis=2)
    elif image.shape[2] == 4:
        image = image[:, :, :3]
    scale = 65535.0 if image.dtype == np.uint16 else 255.0
    return np.ascontiguousarray(image[:, :, ::-1], dtype=np.float32) / np.float32(scale)


def write_image(path: str | os.PathLike[str], rgb: np.ndarray, jpeg_quality: int = 95) -> None:
    """Write RGB ``[H, W, 3]`` (float in [0, 1] or uint8) as PNG or JPEG (by suffix), atomically."""
    path = Path(path)
    array = np.asarray(rgb)
    if array.dtype != np.uint8:
        array = np.clip(np.rint(array * 255.0), 0, 255).astype(np.uint8)
    suffix = path.suffix.lower()
    params = [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality] if suffix in (".jpg", ".jpeg") else []
    ok, encoded = cv2.imencode(suffix, np.ascontiguousarray(array[:, :, ::-1]), params)
    if not ok:
        raise ValueError(f"{path}: cannot encode image as {suffix}")
    write_bytes_atomic(path, encoded.tobytes())


def read_image_size(path: str | os.PathLike[str]) -> tuple[int, int]:
    """(height, width) of a PNG or JPEG from its header, without decoding the pixels.

    Raises :class:`DataFormatError` when the file is missing, not a PNG/JPEG, or its header is broken.
    """
    path = Path(path)
    try:
        with path.open("rb") as handle:
            head = handle.read(24)
            if head[:8] == b"\x89PNG\r\n\x1a\n":
                if len(head) < 24 or head[12:16] != b"IHDR":
                    raise DataFormatError(path, "corrupt PNG header")
                width, height = struct.unpack(">II", head[16:24])
                return int(height), int(width)
            if head[:2] == b"\xff\xd8":
                return _jpeg_size(path, handle)
    except OSError as err:
        raise DataFormatError(path, f"cannot read image file ({err.strerror or err})") from err
    raise DataFormatError(path, "not a PNG or JPEG image (bad signature)")


_JPEG_FRAME_MARKERS = frozenset(
    {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}
)


def _jpeg_size(path: Path, handle: IO[bytes]) -> tuple[int, int]:
    """Walk the JPEG segments from the start of the file (skipping EXIF, ICC, ... of any size) to the
    frame header, which holds the size."""
    pos = 2
    while True:
        handle.seek(pos)
        header = handle.read(4)
        if len(header) < 2 or header[0] != 0xFF:
            break
        marker = header[1]
        if marker == 0xFF:  # fill byte
            pos += 1
            continue
        if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:  # segments without a length
            pos += 2
            continue
        if marker in (0xD9, 0xDA) or len(header) < 4:  # end of image / scan data before any frame
            break
        if marker in _JPEG_FRAME_MARKERS:
            frame = handle.read(5)
            if len(frame) < 5:
                break
            height, width = struct.unpack(">HH", frame[1:5])
            return int(height), int(width)
        pos += 2 + struct.unpack(">H", header[2:4])[0]
    raise DataFormatError(path, "corrupt JPEG header (no frame size found)")
