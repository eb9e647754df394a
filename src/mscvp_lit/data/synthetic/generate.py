"""Generate synthetic scenes on disk in the DTU and BlendedMVS layouts, with DTU point-cloud ground truth.

Output of ``generate(out, ..., layouts=("dtu",))`` (scans ``scan1 .. scanN``, views 0..V-1, shared arc)::

    out/params.json
    out/dtu_train/Cameras/{v:08d}_cam.txt, Cameras/pair.txt                 (K at the generated size)
    out/dtu_train/Rectified/scan{N}_train/rect_{v+1:03d}_{light}_r5000.png  (lights 0..L-1)
    out/dtu_train/Depths/scan{N}_train/depth_map_{v:04d}.pfm
    out/dtu_test/Cameras/..., Rectified/scan{N}/rect_{v+1:03d}_3_r5000.png, Depths/scan{N}/depth_map_{v:04d}.pfm
    out/dtu_gt/Points/stl/stl{N:03d}_total.ply, ObsMask/ObsMask{N}_10.mat, ObsMask/Plane{N}.mat  (any layout)

and with ``"blendedmvs"``: ``out/blendedmvs/{scan}/blended_images/{v:08d}.jpg`` (+ ``_masked.jpg``),
``cams/{v:08d}_cam.txt`` (4-number depth line), ``cams/pair.txt``, ``rendered_depth_maps/{v:08d}.pfm``,
``training_list.txt``, ``validation_list.txt``.

Everything is written into a temporary sibling folder that is renamed to ``out`` at the end, so an
interrupted generation never looks complete.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
import tempfile
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import scipy.io
import scipy.ndimage
import trimesh

from mscvp_lit.formats import (
    CameraFile,
    atomic_open,
    write_cam_file,
    write_image,
    write_pair_file,
    write_pfm,
    write_scan_list,
)

from .render import (
    DTU_DEPTH_INTERVAL,
    DTU_DEPTH_MIN,
    Camera,
    RenderedView,
    camera_arc,
    light_directions,
    pair_scores,
    render_view,
)
from .scene import ARRANGEMENTS, BACKDROP, DEFAULT_ARRANGEMENT, Scene, make_scene, matmul, sample_surfaces

GENERATOR_VERSION = 1
TEST_LIGHT = 3
OBS_MASK_RES_MM = 4.0
GT_SPACING_MM = 1.5


@dataclass(frozen=True)
class SyntheticParams:
    """Everything that determines the generated files (their hash names the cache folder)."""

    num_scenes: int = 8
    num_views: int = 10
    num_lights: int = 7
    height: int = 128
    width: int = 160
    seed: int = 0
    layouts: tuple[str, ...] = ("dtu",)
    arrangement: str = DEFAULT_ARRANGEMENT

    def __post_init__(self) -> None:
        if self.num_scenes < 1 or self.num_views < 2 or self.num_lights < 1:
            raise ValueError(f"synthetic scenes: need >= 1 scene, >= 2 views and >= 1 light, got {self}")
        if self.num_lights <= TEST_LIGHT and "dtu" in self.layouts:
            raise ValueError(f"the DTU layouts need light {TEST_LIGHT}: num_lights must be > {TEST_LIGHT}")
        if self.height < 16 or self.width < 16:
            raise ValueError(f"synthetic image size {self.height}x{self.width} is too small")
        unknown = set(self.layouts) - {"dtu", "blendedmvs"}
        if unknown or not self.layouts:
            raise ValueError(f"unknown synthetic layouts {sorted(unknown)}; choose from 'dtu', 'blendedmvs'")
        if self.arrangement not in ARRANGEMENTS:
            raise ValueError(
                f"unknown synthetic scene arrangement {self.arrangement!r}; choose from {', '.join(ARRANGEMENTS)}"
            )

    def record(self) -> dict[str, object]:
        """The parameters as ``params.json`` stores them. The default arrangement is left out, so that
        scenes generated before arrangements existed keep their record (and their cache folder)."""
        fields = asdict(self)
        if self.arrangement == DEFAULT_ARRANGEMENT:
            del fields["arrangement"]
        return {"version": GENERATOR_VERSION, **fields}

    def digest(self) -> str:
        payload = json.dumps(self.record(), sort_keys=True)
        return hashlib.sha1(payload.encode()).hexdigest()[:12]


def scan_name(index: int) -> str:
    """Scene ``index`` (0-based) is DTU-style scan ``scan{index+1}``."""
    return f"scan{index + 1}"


def generate(out: str | os.PathLike[str], params: SyntheticParams) -> Path:
    """Generate the scenes of ``params`` into ``out`` (which must not exist yet). Returns ``out``."""
    out = Path(out)
    if out.exists():
        raise FileExistsError(f"{out}: already exists; choose a new folder")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent))
    try:
        _generate_into(tmp, params)
        os.rename(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def ensure_generated(
    cache_root: str | os.PathLike[str], params: SyntheticParams, name: str | None = None
) -> Path:
    """The folder ``cache_root/<name>`` (default name: the params hash), generating it first when it is
    not complete yet. Raises ValueError when it holds scenes generated with other parameters."""
    target = Path(cache_root) / (name or params.digest())
    if not (target / "params.json").is_file():
        try:
            generate(target, params)
        except (FileExistsError, OSError):
            # another process finished the same generation first
            if not (target / "params.json").is_file():
                raise
    stored = json.loads((target / "params.json").read_text())
    expected = json.loads(json.dumps(params.record()))
    if any(stored.get(key) != value for key, value in expected.items()):
        raise ValueError(
            f"{target}: holds synthetic scenes generated with other parameters ({target / 'params.json'}); "
            "delete the folder or choose another cache_dir"
        )
    return target


def _generate_into(root: Path, params: SyntheticParams) -> None:
    cameras = camera_arc(params.num_views, params.height, params.width)
    lights = light_directions(params.num_lights)
    pairs = pair_scores(cameras)
    scans = [scan_name(i) for i in range(params.num_scenes)]
    if "dtu" in params.layouts:
        for sub in ("dtu_train", "dtu_test"):
            _write_dtu_cameras(root / sub / "Cameras", cameras, pairs)
    for index, scan in enumerate(scans):
        scene = make_scene(params.arrangement, params.seed * 100003 + index)
        views = [render_view(scene, cam, lights) for cam in cameras]
        if "dtu" in params.layouts:
            _write_dtu_scan(root, scan, views)
        _write_dtu_ground_truth(root / "dtu_gt", index + 1, scene, cameras, views)
        if "blendedmvs" in params.layouts:
            _write_blendedmvs_scan(root / "blendedmvs" / scan, cameras, pairs, views)
    if "blendedmvs" in params.layouts:
        num_val = 1 if len(scans) > 1 else 0
        write_scan_list(root / "blendedmvs" / "training_list.txt", scans[: len(scans) - num_val] or scans)
        write_scan_list(root / "blendedmvs" / "validation_list.txt", scans[len(scans) - num_val :] or scans)
    with atomic_open(root / "params.json", "w") as handle:
        json.dump({**params.record(), "scans": scans}, handle, indent=2)


def _dtu_camera(camera: Camera) -> CameraFile:
    return CameraFile(camera.extrinsic, camera.intrinsic, DTU_DEPTH_MIN, DTU_DEPTH_INTERVAL)


def _write_dtu_cameras(
    folder: Path, cameras: Sequence[Camera], pairs: dict[int, list[tuple[int, float]]]
) -> None:
    for view, camera in enumerate(cameras):
        write_cam_file(folder / f"{view:08d}_cam.txt", _dtu_camera(camera))
    write_pair_file(folder / "pair.txt", pairs)


def _write_dtu_scan(root: Path, scan: str, views: Sequence[RenderedView]) -> None:
    train, test = root / "dtu_train", root / "dtu_test"
    for view, rendered in enumerate(views):
        for light, image in enumerate(rendered.images):
            write_image(
                train / "Rectified" / f"{scan}_train" / f"rect_{view + 1:03d}_{light}_r5000.png", image
            )
        write_pfm(train / "Depths" / f"{scan}_train" / f"depth_map_{view:04d}.pfm", rendered.depth)
        write_image(
            test / "Rectified" / scan / f"rect_{view + 1:03d}_{TEST_LIGHT}_r5000.png",
            rendered.images[TEST_LIGHT],
        )
        write_pfm(test / "Depths" / scan / f"depth_map_{view:04d}.pfm", rendered.depth)


def _write_blendedmvs_scan(
    folder: Path,
    cameras: Sequence[Camera],
    pairs: dict[int, list[tuple[int, float]]],
    views: Sequence[RenderedView],
) -> None:
    for view, (camera, rendered) in enumerate(zip(cameras, views, strict=True)):
        valid = rendered.depth[rendered.depth > 0]
        dmin, dmax = float(valid.min()) * 0.95, float(valid.max()) * 1.05
        num = 128
        cam = CameraFile(camera.extrinsic, camera.intrinsic, dmin, (dmax - dmin) / (num - 1), num, dmax)
        write_cam_file(folder / "cams" / f"{view:08d}_cam.txt", cam)
        image = rendered.images[TEST_LIGHT]
        write_image(folder / "blended_images" / f"{view:08d}.jpg", image)
        masked = image * (rendered.surface != BACKDROP)[:, :, None]
        write_image(folder / "blended_images" / f"{view:08d}_masked.jpg", masked)
        write_pfm(folder / "rendered_depth_maps" / f"{view:08d}.pfm", rendered.depth)
    write_pair_file(folder / "cams" / "pair.txt", pairs)


def visible_points(
    points: np.ndarray, cameras: Sequence[Camera], views: Sequence[RenderedView], min_views: int = 2
) -> np.ndarray:
    """Bool [M]: the point is seen (in front, inside the image, not occluded: within 0.5 % of the rendered
    depth) by at least ``min_views`` cameras."""
    count = np.zeros(points.shape[0], dtype=np.int64)
    for camera, rendered in zip(cameras, views, strict=True):
        cam_pts = matmul(points, camera.extrinsic[:3, :3].T) + camera.extrinsic[:3, 3]
        z = cam_pts[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = matmul(cam_pts, camera.intrinsic.T)
            u = np.rint(uv[:, 0] / uv[:, 2]).astype(np.int64, copy=False)
            v = np.rint(uv[:, 1] / uv[:, 2]).astype(np.int64, copy=False)
        inside = (z > 0) & (u >= 0) & (u < camera.width) & (v >= 0) & (v < camera.height)
        rendered_depth = np.zeros_like(z)
        rendered_depth[inside] = rendered.depth[v[inside], u[inside]]
        count += inside & (np.abs(rendered_depth - z) < 0.005 * np.maximum(z, 1e-6))
    return count >= min_views


def _write_dtu_ground_truth(
    gt_root: Path, scan_number: int, scene: Scene, cameras: Sequence[Camera], views: Sequence[RenderedView]
) -> None:
    """Reference points of the true surfaces seen by >= 2 cameras, the observation mask around them, and
    the ground plane (points above it count for completeness)."""
    points = sample_surfaces(scene, GT_SPACING_MM, ground_half_extent=200.0, seed=scene.seed)
    points = points[visible_points(points, cameras, views)]
    ply = gt_root / "Points" / "stl" / f"stl{scan_number:03d}_total.ply"
    ply.parent.mkdir(parents=True, exist_ok=True)
    data = trimesh.PointCloud(points.astype(np.float64)).export(file_type="ply")
    with atomic_open(ply, "wb") as handle:
        handle.write(data)
    res = OBS_MASK_RES_MM
    bb = np.stack([points.min(axis=0) - 2 * res, points.max(axis=0) + 2 * res])
    shape = tuple(int(s) for s in np.rint((bb[1] - bb[0]) / res).astype(np.int64) + 1)
    grid = np.zeros(shape, dtype=bool)
    idx = np.rint((points - bb[0]) / res).astype(np.int64)
    grid[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    grid = scipy.ndimage.binary_dilation(grid, iterations=2)
    _savemat(
        gt_root / "ObsMask" / f"ObsMask{scan_number}_10.mat",
        {"ObsMask": grid, "BB": bb, "Res": np.array([[res]])},
    )
    # ground at y = ground_y with y pointing down: "above" means y < ground_y (+5 mm so the ground counts)
    plane = np.array([[0.0], [-1.0], [0.0], [scene.ground_y + 5.0]])
    _savemat(gt_root / "ObsMask" / f"Plane{scan_number}.mat", {"P": plane})


# MAT 5 files start with 116 bytes of free text, where scipy writes the creation time: a fixed text
# instead keeps the generated scenes byte-identical from run to run
_MAT_HEADER_TEXT = b"MATLAB 5.0 MAT-file, written by mscvp_lit's synthetic scene generator".ljust(116)


def _savemat(path: Path, variables: dict[str, np.ndarray]) -> None:
    buffer = io.BytesIO()
    scipy.io.savemat(buffer, variables, do_compression=True)
    data = buffer.getvalue()
    with atomic_open(path, "wb") as handle:
        handle.write(_MAT_HEADER_TEXT + data[len(_MAT_HEADER_TEXT) :])
