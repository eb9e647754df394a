"""Readers and writers for the MVS file formats: PFM, MVSNet camera files, pair.txt, images, scan lists.

Every reader validates what it reads and raises :class:`DataFormatError` naming the file (and the line
where there is one) and the problem. Every writer writes to a temporary file next to the target and
renames it into place, so an interrupted write never leaves a half-written file behind.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import struct
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import cv2
import numpy as np

DTU_NUM_DEPTH_PLANES = 256
"""DTU convention: depth_max = depth_min + 256 * depth_interval."""


DEFAULT_DATA_HINT = (
    "fix or replace the file, or set data.on_bad_sample=skip to leave out the samples that need it"
)


class DataFormatError(ValueError):
    """A data file is missing, unreadable or malformed. The message names the file and the problem;
    ``hint`` says how to fix it (shown by the app after the message)."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        problem: str | None = None,
        line: int | None = None,
        hint: str | None = None,
    ) -> None:
        if problem is None:
            # a DataLoader worker re-raises as ``type(message)``: keep the type, recover the message
            path, problem, line = _from_worker_message(str(path))
        self.path = Path(path)
        self.problem = problem
        self.line = line
        self.hint = hint or DEFAULT_DATA_HINT
        where = f"{self.path}:{line}" if line is not None else str(self.path)
        super().__init__(f"{where}: {problem}")

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (self.path, self.problem, self.line, self.hint))


def _from_worker_message(message: str) -> tuple[str, str, int | None]:
    """(path, problem, line) from the text torch's DataLoader builds around a worker's error: its last
    line is ``...DataFormatError: <path>[:<line>]: <problem>``."""
    last = next(
        (ln for ln in reversed(message.splitlines()) if "DataFormatError: " in ln), message.splitlines()[-1]
    )
    text = last.split("DataFormatError: ", 1)[-1]
    where, _, problem = text.partition(": ")
    path, _, line = where.rpartition(":")
    if path and line.isdigit():
        return path, problem or text, int(line)
    return where, problem or text, None


# --------------------------------------------------------------------------------------------- atomic


def _umask() -> int:
    status = Path("/proc/self/status")
    with contextlib.suppress(OSError, ValueError):
        for line in status.read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    mask = os.umask(0o022)  # elsewhere the only way to read it is to set it
    os.umask(mask)
    return mask


@contextmanager
def atomic_open(
    path: str | os.PathLike[str], mode: str = "w", durable: bool = False, newline: str | None = None
) -> Iterator[IO]:
    """Open a temporary file next to ``path``; on success rename it to ``path``, on error remove it.

    The file gets the mode a plain ``open`` would give it (0666 minus the umask; ``mkstemp`` alone
    makes it 0600). ``durable`` also flushes it to disk before the rename (checkpoints, metrics);
    ``newline`` is ``open``'s (text modes).
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    tmp = Path(tmp_name)
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, mode, newline=newline) as handle:
            yield handle
            if durable:
                handle.flush()
                os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path, "wb") as handle:
        handle.write(data)


# ------------------------------------------------------------------------------------------------ PFM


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


# ---------------------------------------------------------------------------------------------- camera


@dataclass(frozen=True)
class CameraFile:
    """Contents of an MVSNet camera file.

    extrinsic: [4, 4] float64 world-to-camera ``[R | t; 0 0 0 1]``.
    intrinsic: [3, 3] float64 K at the resolution of the image it goes with.
    depth_min, depth_interval: the first two numbers of the depth line.
    depth_num, depth_max: the last two numbers of a 4-number (BlendedMVS) depth line, else None.
    """

    extrinsic: np.ndarray
    intrinsic: np.ndarray
    depth_min: float
    depth_interval: float
    depth_num: int | None = None
    depth_max: float | None = None

    def depth_range(self, num_planes: int = DTU_NUM_DEPTH_PLANES) -> tuple[float, float]:
        """(depth_min, depth_max): the file's depth_max if it has one, else min + num_planes * interval."""
        if self.depth_max is not None:
            return self.depth_min, self.depth_max
        return self.depth_min, self.depth_min + num_planes * self.depth_interval


def _numbers(path: Path, line_no: int, text: str, count: int, what: str) -> list[float]:
    fields = text.split()
    if len(fields) != count:
        raise DataFormatError(path, f"{what}: expected {count} numbers, found {len(fields)}", line=line_no)
    try:
        values = [float(f) for f in fields]
    except ValueError as err:
        raise DataFormatError(path, f"{what}: not a number in {text.strip()!r}", line=line_no) from err
    if not all(math.isfinite(v) for v in values):
        raise DataFormatError(path, f"{what}: non-finite value in {text.strip()!r}", line=line_no)
    return values


def read_cam_file(path: str | os.PathLike[str]) -> CameraFile:
    """Read and validate an MVSNet camera file (``extrinsic`` 4x4, ``intrinsic`` 3x3, depth line).

    The depth line holds ``depth_min depth_interval`` (DTU) or ``depth_min depth_interval depth_num
    depth_max`` (BlendedMVS). Raises :class:`DataFormatError` naming the file and line of a problem.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise DataFormatError(path, f"cannot read camera file ({err})") from err
    lines = [(i + 1, line) for i, line in enumerate(text.splitlines()) if line.strip()]

    def block(keyword: str, start: int, rows: int, cols: int) -> tuple[np.ndarray, int]:
        if start >= len(lines) or lines[start][1].strip().lower() != keyword:
            where = lines[start][0] if start < len(lines) else None
            raise DataFormatError(path, f"expected the line '{keyword}'", line=where)
        values = []
        for r in range(rows):
            idx = start + 1 + r
            if idx >= len(lines):
                raise DataFormatError(path, f"{keyword}: expected {rows} rows, file ends after {r}")
            line_no, line = lines[idx]
            values.append(_numbers(path, line_no, line, cols, f"{keyword} row {r + 1}"))
        return np.array(values, dtype=np.float64), start + 1 + rows

    extrinsic, nxt = block("extrinsic", 0, 4, 4)
    intrinsic, nxt = block("intrinsic", nxt, 3, 3)
    if nxt >= len(lines):
        raise DataFormatError(path, "missing the depth line (depth_min depth_interval [depth_num depth_max])")
    if nxt + 1 < len(lines):
        raise DataFormatError(path, "unexpected extra lines after the depth line", line=lines[nxt + 1][0])
    depth_line_no, depth_line = lines[nxt]
    count = len(depth_line.split())
    if count not in (2, 4):
        raise DataFormatError(
            path,
            f"depth line: expected 2 (depth_min depth_interval) or 4 (depth_min depth_interval depth_num "
            f"depth_max) numbers, found {count}",
            line=depth_line_no,
        )
    depth = _numbers(path, depth_line_no, depth_line, count, "depth line")
    camera = CameraFile(
        extrinsic=extrinsic,
        intrinsic=intrinsic,
        depth_min=depth[0],
        depth_interval=depth[1],
        depth_num=int(depth[2]) if count == 4 else None,
        depth_max=depth[3] if count == 4 else None,
    )
    check_camera(camera, path, depth_line_no)
    return camera


def check_camera(camera: CameraFile, path: str | os.PathLike[str], depth_line: int | None = None) -> None:
    """Validate the extrinsic (rigid, invertible), K (upper triangular, positive focal lengths) and depth
    range. Raises :class:`DataFormatError` naming ``path``."""
    ext, k = camera.extrinsic, camera.intrinsic
    if not np.allclose(ext[3], [0.0, 0.0, 0.0, 1.0], atol=1e-6):
        raise DataFormatError(path, f"extrinsic: last row must be 0 0 0 1, got {ext[3].tolist()}")
    rot = ext[:3, :3]
    det = float(np.linalg.det(rot))
    if abs(det) < 1e-6:
        raise DataFormatError(path, f"extrinsic is not invertible (det R = {det:.3g})")
    if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-3) or det < 0:
        raise DataFormatError(path, f"extrinsic: R is not a rotation (det R = {det:.6g}, R R^T != I)")
    if not np.allclose(k[2], [0.0, 0.0, 1.0], atol=1e-6):
        raise DataFormatError(path, f"intrinsic: last row must be 0 0 1, got {k[2].tolist()}")
    if abs(k[1, 0]) > 1e-9 or k[0, 0] <= 0 or k[1, 1] <= 0:
        raise DataFormatError(path, f"intrinsic: need fx > 0, fy > 0 and K[1,0] = 0, got {k.tolist()}")
    dmin, dmax = camera.depth_range()
    if camera.depth_min <= 0 or camera.depth_interval <= 0 or not dmax > dmin:
        raise DataFormatError(
            path,
            f"bad depth range: depth_min {camera.depth_min}, interval {camera.depth_interval}, max {dmax}",
            line=depth_line,
        )


def format_cam_file(camera: CameraFile) -> str:
    """The text of an MVSNet camera file (2- or 4-number depth line, as ``camera`` has)."""
    rows = ["extrinsic"]
    rows += [" ".join(f"{v:.8f}" for v in row) for row in camera.extrinsic]
    rows += ["", "intrinsic"]
    rows += [" ".join(f"{v:.8f}" for v in row) for row in camera.intrinsic]
    rows.append("")
    if camera.depth_max is None:
        rows.append(f"{camera.depth_min:.6f} {camera.depth_interval:.6f}")
    else:
        num = camera.depth_num if camera.depth_num is not None else 0
        rows.append(f"{camera.depth_min:.6f} {camera.depth_interval:.6f} {num} {camera.depth_max:.6f}")
    return "\n".join(rows) + "\n"


def write_cam_file(path: str | os.PathLike[str], camera: CameraFile) -> None:
    """Write an MVSNet camera file atomically."""
    with atomic_open(path, "w") as handle:
        handle.write(format_cam_file(camera))


# ------------------------------------------------------------------------------------------------ pair


def read_pair_file(path: str | os.PathLike[str]) -> dict[int, list[tuple[int, float]]]:
    """Read an MVSNet pair.txt: view id -> [(source id, score), ...] best first, in file order.

    Checks the view count, duplicate reference ids, the source count on each line, that no view is its
    own source and that no source is listed twice. Raises :class:`DataFormatError` naming the file and line.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise DataFormatError(path, f"cannot read pair file ({err})") from err
    lines = [(i + 1, line) for i, line in enumerate(text.splitlines()) if line.strip()]
    if not lines:
        raise DataFormatError(path, "empty pair file")

    def integer(line_no: int, token: str, what: str) -> int:
        try:
            return int(token)
        except ValueError as err:
            raise DataFormatError(path, f"{what}: expected an integer, got {token!r}", line=line_no) from err

    first_no, first = lines[0]
    fields = first.split()
    if len(fields) != 1:
        raise DataFormatError(path, f"first line must hold the number of views, got {first.strip()!r}", 1)
    num_views = integer(first_no, fields[0], "number of views")
    if num_views <= 0:
        raise DataFormatError(path, f"number of views must be positive, got {num_views}", line=first_no)
    if len(lines) - 1 != 2 * num_views:
        raise DataFormatError(
            path, f"header says {num_views} views ({2 * num_views} lines), found {len(lines) - 1} lines"
        )
    pairs: dict[int, list[tuple[int, float]]] = {}
    for k in range(num_views):
        ref_no, ref_line = lines[1 + 2 * k]
        ref_fields = ref_line.split()
        if len(ref_fields) != 1:
            raise DataFormatError(path, f"expected one view id, got {ref_line.strip()!r}", line=ref_no)
        ref = integer(ref_no, ref_fields[0], "view id")
        if ref < 0:
            raise DataFormatError(path, f"negative view id {ref}", line=ref_no)
        if ref in pairs:
            raise DataFormatError(path, f"view {ref} listed twice", line=ref_no)
        src_no, src_line = lines[2 + 2 * k]
        tokens = src_line.split()
        count = integer(src_no, tokens[0], "number of sources")
        if count < 0 or len(tokens) != 1 + 2 * count:
            raise DataFormatError(
                path,
                f"view {ref}: says {count} sources, which needs {1 + 2 * count} fields, found {len(tokens)}",
                line=src_no,
            )
        sources: list[tuple[int, float]] = []
        for j in range(count):
            src = integer(src_no, tokens[1 + 2 * j], "source view id")
            try:
                score = float(tokens[2 + 2 * j])
            except ValueError as err:
                raise DataFormatError(path, f"bad score {tokens[2 + 2 * j]!r}", line=src_no) from err
            if src == ref:
                raise DataFormatError(path, f"view {ref} lists itself as a source", line=src_no)
            if src < 0:
                raise DataFormatError(path, f"negative source view id {src}", line=src_no)
            if any(src == seen for seen, _ in sources):
                raise DataFormatError(path, f"view {ref} lists source view {src} twice", line=src_no)
            sources.append((src, score))
        pairs[ref] = sources
    return pairs


def pair_line_numbers(path: str | os.PathLike[str]) -> dict[int, int]:
    """Line number (1-based) of the source line of every view in a valid pair.txt, for error messages."""
    lines = [(i + 1, line) for i, line in enumerate(Path(path).read_text().splitlines()) if line.strip()]
    return {int(lines[1 + 2 * k][1]): lines[2 + 2 * k][0] for k in range((len(lines) - 1) // 2)}


def write_pair_file(path: str | os.PathLike[str], pairs: dict[int, list[tuple[int, float]]]) -> None:
    """Write an MVSNet pair.txt atomically (views in dict order, sources in list order)."""
    rows = [str(len(pairs))]
    for ref, sources in pairs.items():
        rows.append(str(ref))
        rows.append(" ".join([str(len(sources))] + [f"{src} {score:.4f}" for src, score in sources]))
    with atomic_open(path, "w") as handle:
        handle.write("\n".join(rows) + "\n")


# ----------------------------------------------------------------------------------------------- image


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


# ------------------------------------------------------------------------------------------- scan list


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


__all__ = [
    "DTU_NUM_DEPTH_PLANES",
    "CameraFile",
    "DataFormatError",
    "atomic_open",
    "check_camera",
    "format_cam_file",
    "read_cam_file",
    "read_image",
    "read_image_size",
    "read_pair_file",
    "read_pfm",
    "read_pfm_header",
    "read_scan_list",
    "write_cam_file",
    "write_image",
    "write_pair_file",
    "write_pfm",
    "write_scan_list",
]
