"""Loaders for the DTU evaluation ground truth (observation masks, planes, STL reference clouds).

Layout under ``<dtu_gt_root>``::

    Points/stl/stl{N:03d}_total.ply     reference points
    ObsMask/ObsMask{N}_10.mat           ObsMask (3-D voxel grid), BB (2x3), Res (scalar)
    ObsMask/Plane{N}.mat                P (4x1), points with P . [x y z 1] > 0 are above the table
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.io
import trimesh


@dataclass(frozen=True)
class ObservationMask:
    """DTU observation mask: ``mask`` [nx,ny,nz] bool, ``bb`` [2,3] (min row, max row), ``res`` voxel size."""

    mask: np.ndarray
    bb: np.ndarray
    res: float


def scan_number(scan: str | int) -> int:
    """DTU scan number from ``"scan24"``, ``"24"`` or ``24``."""
    if isinstance(scan, int):
        return scan
    match = re.fullmatch(r"(?:scan)?0*(\d+)", str(scan))
    if match is None:
        raise ValueError(f"not a DTU scan name: {scan!r} (expected 'scan<N>')")
    return int(match.group(1))


def dtu_gt_paths(root: str | Path, scan: str | int) -> dict[str, Path]:
    """Paths of the three ground-truth files of one scan (keys ``stl``, ``obs_mask``, ``plane``)."""
    n = scan_number(scan)
    root = Path(root)
    return {
        "stl": root / "Points" / "stl" / f"stl{n:03d}_total.ply",
        "obs_mask": root / "ObsMask" / f"ObsMask{n}_10.mat",
        "plane": root / "ObsMask" / f"Plane{n}.mat",
    }


def missing_gt_files(root: str | Path, scan: str | int) -> list[Path]:
    """The ground-truth files of ``scan`` that do not exist."""
    return [p for p in dtu_gt_paths(root, scan).values() if not p.is_file()]


def _load_mat(path: Path, variables: tuple[str, ...]) -> dict[str, np.ndarray]:
    if not path.is_file():
        raise FileNotFoundError(f"DTU ground-truth file not found: {path}")
    try:
        content = scipy.io.loadmat(str(path), variable_names=list(variables))
    except NotImplementedError as err:  # MATLAB v7.3 (HDF5) files
        raise ValueError(f"{path}: MATLAB v7.3 files are not supported, re-save with -v7") from err
    except Exception as err:
        raise ValueError(f"{path}: not a readable MATLAB .mat file ({err})") from err
    missing = [v for v in variables if v not in content]
    if missing:
        found = sorted(k for k in content if not k.startswith("__"))
        raise ValueError(f"{path}: missing variable(s) {missing} (found {found})")
    return content


def load_obs_mask(path: str | Path) -> ObservationMask:
    """Load ``ObsMask{N}_10.mat``."""
    path = Path(path)
    content = _load_mat(path, ("ObsMask", "BB", "Res"))
    mask = np.asarray(content["ObsMask"]).astype(bool)
    bb = np.asarray(content["BB"], dtype=np.float64)
    res = np.asarray(content["Res"], dtype=np.float64)
    if mask.ndim != 3:
        raise ValueError(f"{path}: ObsMask must be a 3-D grid, got shape {mask.shape}")
    if bb.shape != (2, 3):
        raise ValueError(f"{path}: BB must be 2x3, got shape {bb.shape}")
    if res.size != 1 or not float(res.reshape(-1)[0]) > 0:
        raise ValueError(f"{path}: Res must be one positive number, got {res.reshape(-1)[:4]}")
    return ObservationMask(mask=mask, bb=bb, res=float(res.reshape(-1)[0]))


def load_plane(path: str | Path) -> np.ndarray:
    """Load ``Plane{N}.mat``: the plane [4] (float64)."""
    path = Path(path)
    plane = np.asarray(_load_mat(path, ("P",))["P"], dtype=np.float64).reshape(-1)
    if plane.shape != (4,):
        raise ValueError(f"{path}: P must have 4 entries, got {plane.size}")
    return plane


def load_ply_points(path: str | Path) -> np.ndarray:
    """Vertices [N,3] float64 of a PLY file (point cloud or mesh)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"PLY file not found: {path}")
    try:
        geometry = trimesh.load(str(path), process=False)
    except Exception as err:
        raise ValueError(f"{path}: not a readable PLY file ({err})") from err
    vertices = getattr(geometry, "vertices", None)
    if vertices is None:
        raise ValueError(f"{path}: no vertices found")
    vertices = np.asarray(vertices, dtype=np.float64)
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        raise ValueError(f"{path}: vertices have shape {vertices.shape}, expected [N,3]")
    return vertices


def load_dtu_gt(root: str | Path, scan: str | int) -> tuple[np.ndarray, ObservationMask, np.ndarray]:
    """STL points [M,3], observation mask and plane [4] of one scan."""
    paths = dtu_gt_paths(root, scan)
    return load_ply_points(paths["stl"]), load_obs_mask(paths["obs_mask"]), load_plane(paths["plane"])
