"""Write a sparse reconstruction as an MVSNet scene folder (the ``mvsnet_folder`` layout).

Pure numpy: a :class:`SparseScene` (pinhole views + the sparse points each view sees) goes to

* ``images/{k:08d}.jpg``   the view's undistorted image,
* ``cams/{k:08d}_cam.txt`` world-to-camera 4x4, pinhole K at the written image size, and the depth line
  ``depth_min depth_interval depth_num depth_max`` (see :func:`depth_ranges`). K follows COLMAP's pixel
  convention: (0, 0) is the top-left corner of the top-left pixel and pixel centres lie at integer + 0.5,
  so the centre of pixel (column u, row v) is ``(u + 0.5, v + 0.5)``; a resize by (sx, sy) scales
  (fx, cx) by sx and (fy, cy) by sy exactly, a crop subtracts its top-left offset,
* ``pair.txt``             up to ``num_sources`` source views per view by :func:`view_selection_scores`,
* ``source_images.txt``    line k: the input file name view k came from,

written into a temporary folder beside the target and renamed into place, so a failure leaves no
half-written scene behind.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mscvp_lit.formats import (
    DTU_NUM_DEPTH_PLANES,
    CameraFile,
    current_umask,
    read_image,
    write_bytes_atomic,
    write_cam_file,
    write_image,
    write_pair_file,
)

# View selection: the angle at which a shared point counts most, and the fall-off below and above it
# (degrees). MVSNet chose (5, 1, 10) for DTU's wide ring of cameras; on a hand-held sequence its steep near
# side picks sources 6-9 frames away. (3, 2, 10) picks the baselines real-frame training pairs have and
# cut the held-out depth error by a third (experiments/README.md, "View selection for own photos").
THETA0_DEG = 3.0
SIGMA1_DEG = 2.0
SIGMA2_DEG = 10.0
MVSNET_VIEW_ANGLES = (5.0, 1.0, 10.0)
NUM_SOURCES = 10
DEPTH_PERCENTILES = (1.0, 99.0)
DEPTH_MARGIN = (0.5, 0.25)


class SceneError(ValueError):
    """Bad input for a scene; the message names the path or view and the problem."""


@dataclass(frozen=True)
class SparseView:
    """One registered view.

    name: the input image's file name (relative to the input folder), for ``source_images.txt``.
    image: the file holding the view's undistorted pixels (copied when it is a JPEG, else re-encoded).
    intrinsic: [3, 3] pinhole K at ``size``. extrinsic: [4, 4] world-to-camera.
    size: (height, width) of ``image``. point_ids: int64 [P_i] rows of ``SparseScene.points`` it sees.
    """

    name: str
    image: Path
    intrinsic: np.ndarray
    extrinsic: np.ndarray
    size: tuple[int, int]
    point_ids: np.ndarray


@dataclass(frozen=True)
class SparseScene:
    """Registered views (in output order) and the sparse points, ``points`` [P, 3] float64 world."""

    views: list[SparseView]
    points: np.ndarray


def camera_centre(extrinsic: np.ndarray) -> np.ndarray:
    """[3] world position of a camera from its [4, 4] world-to-camera matrix."""
    return -extrinsic[:3, :3].T @ extrinsic[:3, 3]


def view_selection_scores(
    scene: SparseScene,
    theta0: float = THETA0_DEG,
    sigma1: float = SIGMA1_DEG,
    sigma2: float = SIGMA2_DEG,
) -> np.ndarray:
    """[V, V] symmetric pair scores (zero diagonal): MVSNet's view selection score.

    Every point seen by both views adds ``exp(-(theta - theta0)^2 / (2 sigma^2))``, theta the angle in
    degrees between the rays from the point to the two camera centres, sigma = sigma1 for
    theta <= theta0 and sigma2 above (defaults: see ``THETA0_DEG``; MVSNet's own are ``MVSNET_VIEW_ANGLES``).
    """
    num = len(scene.views)
    centres = np.stack([camera_centre(v.extrinsic) for v in scene.views]) if num else np.zeros((0, 3))
    ids = [np.unique(v.point_ids.astype(np.int64)) for v in scene.views]
    scores = np.zeros((num, num))
    for i in range(num):
        for j in range(i + 1, num):
            shared = np.intersect1d(ids[i], ids[j], assume_unique=True)
            if shared.size == 0:
                continue
            points = scene.points[shared]
            ray_i = centres[i] - points
            ray_j = centres[j] - points
            cos = np.sum(ray_i * ray_j, axis=1) / (
                np.linalg.norm(ray_i, axis=1) * np.linalg.norm(ray_j, axis=1) + 1e-12
            )
            theta = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
            sigma = np.where(theta <= theta0, sigma1, sigma2)
            scores[i, j] = scores[j, i] = float(np.exp(-((theta - theta0) ** 2) / (2 * sigma**2)).sum())
    return scores


def select_sources(scores: np.ndarray, num_sources: int = NUM_SOURCES) -> dict[int, list[tuple[int, float]]]:
    """View k -> up to ``num_sources`` (source, score) best first; only sources with a positive score."""
    pairs: dict[int, list[tuple[int, float]]] = {}
    for ref in range(scores.shape[0]):
        order = [int(j) for j in np.argsort(-scores[ref], kind="stable") if j != ref and scores[ref, j] > 0]
        pairs[ref] = [(j, float(scores[ref, j])) for j in order[:num_sources]]
    return pairs


def _depths_in_view(view: SparseView, points: np.ndarray, inside: bool) -> np.ndarray:
    """Camera-frame depths of ``points`` in front of ``view`` (and, if ``inside``, inside its image)."""
    cam = points @ view.extrinsic[:3, :3].T + view.extrinsic[:3, 3]
    keep = cam[:, 2] > 0
    if inside:
        pix = cam[keep] @ view.intrinsic.T
        uv = pix[:, :2] / pix[:, 2:3]
        height, width = view.size
        within = (uv[:, 0] >= 0) & (uv[:, 0] < width) & (uv[:, 1] >= 0) & (uv[:, 1] < height)
        return cam[keep][within, 2]
    return cam[keep, 2]


def depth_ranges(
    scene: SparseScene,
    percentiles: tuple[float, float] = DEPTH_PERCENTILES,
    margin: tuple[float, float] = DEPTH_MARGIN,
) -> list[tuple[float, float]]:
    """Per view (depth_min, depth_max) from the depths of the sparse points in the view's frustum.

    Every scene point in front of the view that projects inside its image counts, whether the view
    matched it or not: SfM points are sparse on near, plain surfaces, and a neighbour may have matched
    what this view did not. depth_min = (1 - margin[0]) * the low percentile, depth_max = (1 + margin[1])
    * the high percentile (defaults: 1st / 99th percentile, margins 0.5 / 0.25; the near side gets more
    room because that is where points are missing).
    """
    low, high = percentiles
    near_margin, far_margin = margin
    if not 0 <= low < high <= 100:
        raise SceneError(f"depth percentiles must satisfy 0 <= low < high <= 100, got {percentiles}")
    if not (0 <= near_margin < 1 and far_margin >= 0):
        raise SceneError(f"depth margins must be near in [0, 1) and far >= 0, got {margin}")
    ranges = []
    for k, view in enumerate(scene.views):
        depths = _depths_in_view(view, scene.points, inside=True)
        if depths.size == 0:
            raise SceneError(f"view {k} ({view.name}): no sparse point in front of the camera")
        near, far = np.percentile(depths, [low, high])
        near, far = (1 - near_margin) * float(near), (1 + far_margin) * float(far)
        if not (math.isfinite(near) and math.isfinite(far) and 0 < near < far):
            raise SceneError(f"view {k} ({view.name}): degenerate depth range [{near}, {far}]")
        ranges.append((near, far))
    return ranges


def _fresh_dir_next_to(target: Path) -> Path:
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    os.chmod(tmp, 0o777 & ~current_umask())  # mkdtemp makes it 0700
    return tmp


def check_output_dir(out: Path, overwrite: bool) -> None:
    """Raise :class:`SceneError` when ``out`` cannot receive a scene (before any work is done)."""
    if out.exists() and not out.is_dir():
        raise SceneError(f"{out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not overwrite:
        raise SceneError(f"{out}: exists and is not empty (pass --overwrite to replace it)")
    parent = out.parent
    if parent.exists() and not os.access(parent, os.W_OK | os.X_OK):
        raise SceneError(f"{parent}: not writable")


def _replace_dir(tmp: Path, out: Path) -> None:
    """Move the finished ``tmp`` to ``out``; an old ``out`` is only deleted once the new one is there."""
    if not out.exists():
        os.replace(tmp, out)
        return
    if not any(out.iterdir()):
        out.rmdir()
        os.replace(tmp, out)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", dir=out.parent))
    old.rmdir()
    os.replace(out, old)
    try:
        os.replace(tmp, out)
    except BaseException:
        os.replace(old, out)
        raise
    shutil.rmtree(old, ignore_errors=True)


def _write_view_image(source: Path, target: Path) -> None:
    if source.suffix.lower() in (".jpg", ".jpeg"):
        write_bytes_atomic(target, source.read_bytes())
    else:
        write_image(target, read_image(source))


def write_scene(
    scene: SparseScene,
    out: str | os.PathLike[str],
    overwrite: bool = False,
    num_sources: int = NUM_SOURCES,
    depth_planes: int = DTU_NUM_DEPTH_PLANES,
    percentiles: tuple[float, float] = DEPTH_PERCENTILES,
    margin: tuple[float, float] = DEPTH_MARGIN,
    view_angles: tuple[float, float, float] = (THETA0_DEG, SIGMA1_DEG, SIGMA2_DEG),
    extra: Callable[[Path], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[int, list[tuple[int, float]]]:
    """Write ``scene`` to ``out`` (layout in the module docstring); returns the pair list written.

    ``view_angles``: (theta0, sigma1, sigma2) of :func:`view_selection_scores`. ``extra(tmp_dir)`` may add files before the folder is moved into place; ``progress(done, total)`` is
    called after each view. Raises :class:`SceneError` for an unusable ``out`` or scene.
    """
    out = Path(out)
    check_output_dir(out, overwrite)
    if depth_planes < 2:
        raise SceneError(f"depth planes must be >= 2, got {depth_planes}")
    ranges = depth_ranges(scene, percentiles, margin)
    theta0, sigma1, sigma2 = view_angles
    if not (theta0 > 0 and sigma1 > 0 and sigma2 > 0):
        raise SceneError(f"view angles (theta0, sigma1, sigma2) must be > 0 degrees, got {view_angles}")
    pairs = select_sources(view_selection_scores(scene, theta0, sigma1, sigma2), num_sources)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = _fresh_dir_next_to(out)
    try:
        for k, (view, (near, far)) in enumerate(zip(scene.views, ranges, strict=True)):
            _write_view_image(view.image, tmp / "images" / f"{k:08d}.jpg")
            camera = CameraFile(
                extrinsic=np.asarray(view.extrinsic, dtype=np.float64),
                intrinsic=np.asarray(view.intrinsic, dtype=np.float64),
                depth_min=near,
                depth_interval=(far - near) / (depth_planes - 1),
                depth_num=depth_planes,
                depth_max=far,
            )
            write_cam_file(tmp / "cams" / f"{k:08d}_cam.txt", camera)
            if progress is not None:
                progress(k + 1, len(scene.views))
        write_pair_file(tmp / "pair.txt", pairs)
        write_bytes_atomic(tmp / "source_images.txt", "".join(f"{v.name}\n" for v in scene.views).encode())
        if extra is not None:
            extra(tmp)
        _replace_dir(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return pairs
