"""MVSNet camera files (``extrinsic`` 4x4, ``intrinsic`` 3x3, depth line): read, check, format, write."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mscvp_lit.errors import DataFormatError
from mscvp_lit.formats.atomic import atomic_open

DTU_NUM_DEPTH_PLANES = 256
"""DTU convention: depth_max = depth_min + 256 * depth_interval."""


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
