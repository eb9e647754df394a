"""Coloured point clouds as binary PLY."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from mscvp_lit.formats.atomic import write_bytes_atomic


def write_ply(path: str | Path, points: np.ndarray, colors: np.ndarray) -> Path:
    """Write a binary PLY with vertex colours atomically: points [N, 3], colors [N, 3] uint8 RGB."""
    import trimesh  # here: importing it takes about a second, which readers of other formats need not pay

    path = Path(path)
    if len(points):
        rgba = np.concatenate([colors, np.full((len(colors), 1), 255, np.uint8)], axis=1)
        cloud = trimesh.PointCloud(vertices=points.astype(np.float64), colors=rgba)
        data = cloud.export(file_type="ply", encoding="binary")
    else:
        # trimesh does not export an empty cloud: write a valid PLY with zero vertices
        header = io.StringIO()
        header.write("ply\nformat binary_little_endian 1.0\nelement vertex 0\n")
        header.write("property float x\nproperty float y\nproperty float z\n")
        header.write("property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n")
        data = header.getvalue().encode()
    write_bytes_atomic(path, data if isinstance(data, bytes) else data.encode())
    return path
