"""Export depth maps as a Gipuma / fusibile workspace (for users who have the ``fusibile`` binary).

Layout (the one MVSNet's ``depthfusion.py`` prepares)::

    <root>/cams/<name>.P                 3x4 projection matrix K [R | t], text
    <root>/images/<name>                 the view's image (PNG) when images are given
    <root>/2333__<stem>/disp.dmb         depth (0 where confidence <= threshold)
    <root>/2333__<stem>/normals.dmb      per-pixel camera-frame normals from the depth map

``.dmb``: little-endian int32 type (1), height, width, channels, then float32 data in row-major, channels
interleaved. Suggested fusion call (the paper's settings): see :func:`fusibile_command`.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from mscvp_lit.formats import write_bytes_atomic


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    write_bytes_atomic(path, data)


def dmb_bytes(array: np.ndarray) -> bytes:
    """Encode an [H,W] or [H,W,C] float array as a .dmb file."""
    data = np.ascontiguousarray(array, dtype="<f4")
    height, width = data.shape[:2]
    channels = 1 if data.ndim == 2 else data.shape[2]
    return struct.pack("<iiii", 1, height, width, channels) + data.tobytes()


def read_dmb(path: str | Path) -> np.ndarray:
    """Decode a .dmb file into [H,W] or [H,W,C] float32."""
    raw = Path(path).read_bytes()
    if len(raw) < 16:
        raise ValueError(f"{path}: too short for a .dmb header")
    _, height, width, channels = struct.unpack("<iiii", raw[:16])
    expected = 16 + 4 * height * width * channels
    if len(raw) != expected:
        raise ValueError(f"{path}: {len(raw)} bytes, header {height}x{width}x{channels} needs {expected}")
    data = np.frombuffer(raw, dtype="<f4", offset=16)
    return data.reshape(height, width) if channels == 1 else data.reshape(height, width, channels)


def depth_normals(depth: np.ndarray, intrinsic: np.ndarray) -> np.ndarray:
    """Unit camera-frame normals [H,W,3] of a depth map [H,W], facing the camera (zeros where undefined)."""
    height, width = depth.shape
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float64)
    rays = np.stack([xs, ys, np.ones_like(xs)], -1) @ np.linalg.inv(intrinsic).T
    points = rays * depth[..., None]
    du = np.zeros_like(points)
    dv = np.zeros_like(points)
    du[:, :-1] = points[:, 1:] - points[:, :-1]
    dv[:-1] = points[1:] - points[:-1]
    normals = np.cross(du, dv)
    norm = np.linalg.norm(normals, axis=-1, keepdims=True)
    normals = np.where(norm > 0, normals / np.maximum(norm, 1e-12), 0.0)
    facing = np.sum(normals * points, axis=-1, keepdims=True) > 0
    normals = np.where(facing, -normals, normals)
    normals[depth <= 0] = 0.0
    return normals.astype(np.float32)


def write_gipuma_workspace(
    root: str | Path,
    names: Sequence[str],
    depths: np.ndarray,
    confidences: np.ndarray,
    intrinsics: np.ndarray,
    extrinsics: np.ndarray,
    images: np.ndarray | None = None,
    *,
    conf_threshold: float = 0.8,
) -> Path:
    """Write a fusibile workspace for V views.

    Args:
        names: V image names (e.g. ``00000000.png``). depths, confidences: [V,H,W].
        intrinsics [V,3,3], extrinsics [V,4,4] world-to-camera, images [V,H,W,3] uint8 RGB or None.
    Returns:
        ``root``.
    """
    root = Path(root)
    num_views = len(names)
    if depths.shape[0] != num_views or confidences.shape != depths.shape:
        raise ValueError(
            f"write_gipuma_workspace: {num_views} names but depths {depths.shape}, "
            f"confidences {confidences.shape}"
        )
    for v, name in enumerate(names):
        projection = intrinsics[v].astype(np.float64) @ extrinsics[v][:3, :4].astype(np.float64)
        text = "\n".join(" ".join(f"{x:.10f}" for x in row) for row in projection) + "\n"
        _atomic_write_bytes(root / "cams" / f"{name}.P", text.encode())
        if images is not None:
            ok, encoded = cv2.imencode(
                ".png", cv2.cvtColor(np.ascontiguousarray(images[v]), cv2.COLOR_RGB2BGR)
            )
            if not ok:
                raise RuntimeError(f"could not encode image {name}")
            _atomic_write_bytes(root / "images" / name, encoded.tobytes())
        depth = np.where(confidences[v] > conf_threshold, depths[v], 0.0).astype(np.float32)
        folder = root / f"2333__{Path(name).stem}"
        _atomic_write_bytes(folder / "disp.dmb", dmb_bytes(depth))
        _atomic_write_bytes(folder / "normals.dmb", dmb_bytes(depth_normals(depth, intrinsics[v])))
    return root


def fusibile_command(
    root: str | Path, *, disp_thresh: float = 0.13, num_consistent: int = 3, binary: str = "fusibile"
) -> list[str]:
    """The fusibile call for a workspace (Gipuma settings used by the paper: 0.13 disparity, 3 views)."""
    root = Path(root)
    return [
        binary,
        "-input_folder",
        f"{root}/",
        "-p_folder",
        f"{root}/cams/",
        "-images_folder",
        f"{root}/images/",
        "--depth_min=0.001",
        "--depth_max=100000",
        "--normal_thresh=360",
        f"--disp_thresh={disp_thresh}",
        f"--num_consistent={num_consistent}",
    ]
