"""Photos -> MVSNet scene (mscvp_lit.colmap): the scene writer on fabricated models, ``--sparse`` reading,
bad input, and (slow) poses recovered from real HoloLens frames against the sensor poses."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from helpers import REPO, SUBPROCESS_TIMEOUT_S, cli_env
from mscvp_lit.colmap import bridge
from mscvp_lit.colmap.__main__ import main
from mscvp_lit.colmap.cameras import PhotoInfo, describe_groups, group_photos
from mscvp_lit.colmap.reconstruct import SfMOptions, refines_principal_point
from mscvp_lit.colmap.scene import (
    MVSNET_VIEW_ANGLES,
    SIGMA1_DEG,
    SIGMA2_DEG,
    THETA0_DEG,
    SceneError,
    SparseScene,
    SparseView,
    depth_ranges,
    select_sources,
    view_selection_scores,
    write_scene,
)
from mscvp_lit.data import MVSNetFolderLayout
from mscvp_lit.data.dataset import MVSDataset
from mscvp_lit.data.transforms import SizeFit
from mscvp_lit.errors import DataFormatError
from mscvp_lit.evaluation.sensor import similarity_align
from mscvp_lit.formats import read_cam_file, read_image_size, read_pair_file, write_image

HEIGHT, WIDTH = 48, 64


def look_at(centre: np.ndarray) -> np.ndarray:
    """[4, 4] world-to-camera of an OpenCV camera at ``centre`` looking at the origin (y down)."""
    z = -centre
    z /= np.linalg.norm(z)
    x = np.cross(np.array([0.0, -1.0, 0.0]), z)
    x /= np.linalg.norm(x)
    rot = np.stack([x, np.cross(z, x), z])
    ext = np.eye(4)
    ext[:3, :3], ext[:3, 3] = rot, -rot @ centre
    return ext


def intrinsic(width: int = WIDTH, height: int = HEIGHT, focal: float = 60.0) -> np.ndarray:
    return np.array([[focal, 0, width / 2], [0, focal, height / 2], [0, 0, 1.0]])


def on_circle(angle_deg: float, radius: float = 10.0) -> np.ndarray:
    a = math.radians(angle_deg)
    return np.array([radius * math.sin(a), 0.0, -radius * math.cos(a)])


def texture(seed: int, height: int = HEIGHT, width: int = WIDTH) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (height, width, 3), dtype=np.uint8)


def fabricated_scene(folder: Path, angles: tuple[float, ...] = (-10, -5, 0, 5, 10)) -> SparseScene:
    """Cameras on a circle around a cloud of points, each seeing the points that project into it."""
    points = np.random.default_rng(0).uniform(-2, 2, (200, 3))
    views = []
    for k, angle in enumerate(angles):
        ext, K = look_at(on_circle(angle)), intrinsic()
        cam = points @ ext[:3, :3].T + ext[:3, 3]
        uv = cam @ K.T
        uv = uv[:, :2] / uv[:, 2:]
        seen = np.flatnonzero((cam[:, 2] > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < WIDTH) & (uv[:, 1] >= 0))
        image = folder / f"photo_{k}.png"
        write_image(image, texture(k))
        views.append(SparseView(f"photo_{k}.png", image, K, ext, (HEIGHT, WIDTH), seen))
    return SparseScene(views, points)


# ----------------------------------------------------------------------------------------- pair score


@pytest.mark.parametrize("view_angles", [MVSNET_VIEW_ANGLES, (THETA0_DEG, SIGMA1_DEG, SIGMA2_DEG)])
def test_pair_score_is_the_mvsnet_view_selection_score(view_angles: tuple[float, float, float]) -> None:
    theta0, sigma1, sigma2 = view_angles
    # one point at the origin; the rays to the cameras are the cameras' angles apart
    angles = (0.0, 5.0, 15.0, -3.0)
    views = [
        SparseView(f"{k}", Path("x"), intrinsic(), look_at(on_circle(a)), (HEIGHT, WIDTH), np.array([0]))
        for k, a in enumerate(angles)
    ]
    views.append(
        SparseView("blind", Path("x"), intrinsic(), look_at(on_circle(40)), (HEIGHT, WIDTH), np.array([1]))
    )
    scene = SparseScene(views, np.array([[0.0, 0, 0], [0, 0, 1]]))
    scores = view_selection_scores(scene, theta0, sigma1, sigma2)

    def expected(theta: float) -> float:
        sigma = sigma1 if theta <= theta0 else sigma2
        return math.exp(-((theta - theta0) ** 2) / (2 * sigma**2))

    for i, j in [(0, 1), (0, 2), (1, 2), (0, 3), (1, 3), (2, 3)]:
        assert scores[i, j] == pytest.approx(expected(abs(angles[i] - angles[j])), abs=1e-9)
    assert np.allclose(scores, scores.T) and np.all(np.diag(scores) == 0)
    assert np.all(scores[4] == 0)  # shares no point with anyone
    if view_angles != MVSNET_VIEW_ANGLES:
        assert np.array_equal(scores, view_selection_scores(scene))  # the defaults


def test_default_view_selection_takes_a_hand_held_sequences_near_frames() -> None:
    """Frames 1 degree apart around one point: MVSNet's DTU angles pick sources 5+ frames away, the
    default ones the frames 2-4 degrees away that real-frame training pairs have."""
    views = [
        SparseView(f"{k}", Path("x"), intrinsic(), look_at(on_circle(k)), (HEIGHT, WIDTH), np.array([0]))
        for k in range(12)
    ]
    scene = SparseScene(views, np.zeros((1, 3)))
    default = select_sources(view_selection_scores(scene), num_sources=2)
    mvsnet = select_sources(view_selection_scores(scene, *MVSNET_VIEW_ANGLES), num_sources=2)
    assert [j for j, _ in default[0]] == [3, 4]
    assert [j for j, _ in mvsnet[0]] == [5, 6]


def test_write_scene_refuses_non_positive_view_angles(tmp_path: Path) -> None:
    scene = fabricated_scene(tmp_path)
    with pytest.raises(SceneError, match=r"view angles .* got \(0\.0, 2\.0, 10\.0\)"):
        write_scene(scene, tmp_path / "out", view_angles=(0.0, 2.0, 10.0))
    assert not (tmp_path / "out").exists()


def test_select_sources_best_first_positive_only_capped() -> None:
    scores = np.array([[0, 3, 1, 0], [3, 0, 2, 5], [1, 2, 0, 0], [0, 5, 0, 0]], dtype=float)
    pairs = select_sources(scores, num_sources=2)
    assert pairs == {0: [(1, 3.0), (2, 1.0)], 1: [(3, 5.0), (0, 3.0)], 2: [(1, 2.0), (0, 1.0)], 3: [(1, 5.0)]}


# ---------------------------------------------------------------------------------------- depth range


def test_depth_range_from_the_points_in_the_frustum_with_margins() -> None:
    depths = np.arange(1.0, 101.0)
    points = np.stack([np.zeros(100), np.zeros(100), depths], axis=1)
    # the view matched only the far half: the near points in its frustum count too
    view = SparseView("a", Path("x"), intrinsic(), np.eye(4), (HEIGHT, WIDTH), np.arange(50, 100))
    ((near, far),) = depth_ranges(SparseScene([view], points))
    low, high = np.percentile(depths, [1, 99])
    assert (near, far) == pytest.approx((0.5 * low, 1.25 * high))
    ((near, far),) = depth_ranges(SparseScene([view], points), percentiles=(10, 90), margin=(0.1, 0.2))
    assert (near, far) == pytest.approx((0.9 * np.percentile(depths, 10), 1.2 * np.percentile(depths, 90)))
    with pytest.raises(SceneError, match="near in"):
        depth_ranges(SparseScene([view], points), margin=(1.0, 0.2))


def test_depth_range_ignores_points_behind_or_outside_then_fails() -> None:
    points = np.array([[0.0, 0, 2], [0, 0, 4], [0, 0, -3], [500, 0, 1]])  # behind / outside are ignored
    few = SparseView("few", Path("x"), intrinsic(), np.eye(4), (HEIGHT, WIDTH), np.array([], dtype=np.int64))
    ((near, far),) = depth_ranges(SparseScene([few], points), percentiles=(0, 100), margin=(0.0, 0.0))
    assert (near, far) == pytest.approx((2.0, 4.0))
    away = np.eye(4)
    away[:3, :3] = Rotation.from_euler("y", 180, degrees=True).as_matrix()
    away[2, 3] = -10.0  # every point behind it
    with pytest.raises(SceneError, match="blind"):
        depth_ranges(
            SparseScene(
                [SparseView("blind", Path("x"), intrinsic(), away, (HEIGHT, WIDTH), np.array([0]))], points
            )
        )


# ------------------------------------------------------------------------------------------- writer


def test_write_scene_layout_reads_back_through_the_project(tmp_path: Path) -> None:
    scene = fabricated_scene(tmp_path / "photos")
    out = tmp_path / "scene"
    pairs = write_scene(scene, out, num_sources=3, depth_planes=64)
    assert sorted(p.name for p in out.iterdir()) == ["cams", "images", "pair.txt", "source_images.txt"]
    assert (out / "source_images.txt").read_text().splitlines() == [v.name for v in scene.views]
    assert read_pair_file(out / "pair.txt") == {
        k: [(s, round(v, 4)) for s, v in src] for k, src in pairs.items()
    }
    assert all(len(src) == 3 for src in pairs.values())
    assert [s for s, _ in pairs[2]][:2] in ([1, 3], [3, 1])  # the 5-degree neighbours first
    for k, view in enumerate(scene.views):
        cam = read_cam_file(out / "cams" / f"{k:08d}_cam.txt")
        assert np.allclose(cam.extrinsic, view.extrinsic, atol=1e-7)
        assert np.allclose(cam.intrinsic, view.intrinsic, atol=1e-7)
        assert cam.depth_num == 64 and 0 < cam.depth_min < 10 < cam.depth_max
        assert cam.depth_interval == pytest.approx((cam.depth_max - cam.depth_min) / 63, rel=1e-5)
        assert read_image_size(out / "images" / f"{k:08d}.jpg") == (HEIGHT, WIDTH)
    dataset = MVSDataset(MVSNetFolderLayout(out), ["scene"], 3, depth="none")
    item = dataset[0]
    assert len(dataset) == 5 and item["images"].shape == (3, 3, HEIGHT, WIDTH)
    assert item["view_ids"].tolist()[0] == 0


def test_write_scene_copies_jpeg_bytes(tmp_path: Path) -> None:
    scene = fabricated_scene(tmp_path / "photos", angles=(0, 5, 10))
    jpeg = tmp_path / "photos" / "first.jpg"
    write_image(jpeg, texture(9))
    scene.views[0] = replace(scene.views[0], name="first.jpg", image=jpeg)
    write_scene(scene, tmp_path / "scene")
    assert (tmp_path / "scene" / "images" / "00000000.jpg").read_bytes() == jpeg.read_bytes()


def test_write_scene_refuses_a_non_empty_out_and_leaves_nothing_half_written(tmp_path: Path) -> None:
    scene = fabricated_scene(tmp_path / "photos", angles=(0, 5, 10))
    out = tmp_path / "scene"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    with pytest.raises(SceneError, match=re.escape(str(out))):
        write_scene(scene, out)
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    gone = replace(scene.views[2], name="gone.png", image=tmp_path / "gone.png")
    broken = SparseScene([*scene.views[:2], gone], scene.points)
    with pytest.raises(DataFormatError, match=re.escape("gone.png")):
        write_scene(broken, out, overwrite=True)
    assert [p.name for p in out.iterdir()] == ["keep.txt"]  # the old scene is still there
    assert sorted(p.name for p in tmp_path.iterdir()) == ["photos", "scene"]  # no temporary folder left
    write_scene(scene, out, overwrite=True)
    assert not (out / "keep.txt").exists() and (out / "pair.txt").is_file()


# --------------------------------------------------------------------------------------- CLI, inputs


def photos(folder: Path, count: int = 3) -> Path:
    for k in range(count):
        write_image(folder / f"p{k}.png", texture(k))
    return folder


@pytest.mark.parametrize("case", ["missing", "empty", "out_not_empty"])
def test_cli_bad_input_names_the_path(tmp_path: Path, case: str, capsys: pytest.CaptureFixture[str]) -> None:
    images, out = tmp_path / "images", tmp_path / "scene"
    if case == "empty":
        images.mkdir()
    elif case == "out_not_empty":
        photos(images)
        out.mkdir()
        (out / "x").write_text("")
    assert main(["--images", str(images), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")
    assert str(out if case == "out_not_empty" else images) in err[0]
    assert not out.exists() or case == "out_not_empty"


def test_cli_without_pycolmap_says_how_to_install(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "pycolmap", None)  # import pycolmap now raises ImportError
    assert main(["--images", str(photos(tmp_path / "images")), "--out", str(tmp_path / "scene")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ['pycolmap is not installed: pip install -e ".[colmap]"']


def test_package_imports_without_pycolmap() -> None:
    code = "import sys, mscvp_lit.colmap, mscvp_lit.colmap.__main__; assert 'pycolmap' not in sys.modules"
    subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, env=cli_env(), check=True, timeout=SUBPROCESS_TIMEOUT_S
    )


# ------------------------------------------------------------------------------------------ --sparse


def write_text_model(folder: Path, images: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """A 3-file COLMAP text model of 4 cameras around a point cloud, with its images.

    Cameras: 1 SIMPLE_RADIAL (distorted), 2 PINHOLE. Returns name -> (world-to-camera, K of the model).
    """
    width, height = 80, 60
    folder.mkdir(parents=True)
    (folder / "cameras.txt").write_text(
        f"# fabricated\n1 SIMPLE_RADIAL {width} {height} 70 40 30 -0.08\n2 PINHOLE {width} {height} 70 71 39.5 30.5\n"
    )
    points = np.random.default_rng(1).uniform(-2, 2, (60, 3))
    poses, tracks = {}, {i: [] for i in range(len(points))}
    image_lines = []
    for k, angle in enumerate((-8, -3, 3, 8)):
        name, camera_id = (f"view{k}.png", 1) if k < 2 else (f"view{k}.jpg", 2)
        ext = look_at(on_circle(angle))
        K = (
            np.array([[70.0, 0, 40], [0, 70, 30], [0, 0, 1]])
            if camera_id == 1
            else np.array([[70.0, 0, 39.5], [0, 71, 30.5], [0, 0, 1]])
        )
        poses[name] = (ext, K)
        cam = points @ ext[:3, :3].T + ext[:3, 3]
        uv = cam @ K.T
        uv = uv[:, :2] / uv[:, 2:]
        obs = []
        for pid, (u, v) in enumerate(uv):
            if 0 <= u < width and 0 <= v < height:
                tracks[pid].append((k + 1, len(obs)))
                obs.append(f"{u:.3f} {v:.3f} {pid + 1}")
        qx, qy, qz, qw = Rotation.from_matrix(ext[:3, :3]).as_quat()
        tx, ty, tz = ext[:3, 3]
        image_lines += [f"{k + 1} {qw} {qx} {qy} {qz} {tx} {ty} {tz} {camera_id} {name}", " ".join(obs)]
        write_image(images / name, texture(20 + k, height, width))
    (folder / "images.txt").write_text("\n".join(image_lines) + "\n")
    rows = [
        f"{pid + 1} {x} {y} {z} 128 128 128 0.5 " + " ".join(f"{i} {j}" for i, j in tracks[pid])
        for pid, (x, y, z) in enumerate(points)
        if tracks[pid]
    ]
    (folder / "points3D.txt").write_text("\n".join(rows) + "\n")
    return poses


@pytest.mark.parametrize("fmt", ["txt", "bin"])
def test_sparse_model_to_scene(tmp_path: Path, fmt: str, capsys: pytest.CaptureFixture[str]) -> None:
    pycolmap = pytest.importorskip("pycolmap")
    images, model = tmp_path / "images", tmp_path / "model"
    poses = write_text_model(model, images)
    if fmt == "bin":
        rec = pycolmap.Reconstruction(model)
        binary = tmp_path / "model_bin"
        binary.mkdir()
        rec.write_binary(binary)
        model = binary
    out = tmp_path / "scene"
    assert (
        main(
            [
                *("--images", str(images), "--sparse", str(model), "--out", str(out)),
                "--num-sources",
                "2",
                "--min-views",
                "4",
            ]
        )
        == 0
    )
    summary = json.loads(capsys.readouterr().out)
    assert summary["views"] == 4 and summary["unregistered"] == []
    names = (out / "source_images.txt").read_text().splitlines()
    assert names == sorted(poses)
    undistorted = pycolmap.undistort_camera(
        pycolmap.UndistortCameraOptions(), pycolmap.Reconstruction(model).cameras[1]
    )
    for k, name in enumerate(names):
        cam = read_cam_file(out / "cams" / f"{k:08d}_cam.txt")
        ext, K = poses[name]
        assert np.allclose(cam.extrinsic, ext, atol=1e-6)
        size = read_image_size(out / "images" / f"{k:08d}.jpg")
        if name.endswith(".jpg"):  # pinhole camera: the photo itself, its K
            assert np.allclose(cam.intrinsic, K) and size == (60, 80)
            assert (out / "images" / f"{k:08d}.jpg").read_bytes() == (images / name).read_bytes()
        else:  # undistorted by COLMAP to a pinhole camera of its own size, then brought to the common one
            assert (undistorted.height, undistorted.width) != (60, 80)
            fit = SizeFit.create(undistorted.height, undistorted.width, (60, 80))
            assert np.allclose(cam.intrinsic, fit.intrinsics(undistorted.calibration_matrix()))
            assert size == (60, 80)
    assert summary["size"] == "80x60"
    assert all(len(src) == 2 for src in read_pair_file(out / "pair.txt").values())
    assert pycolmap.Reconstruction(out / "sparse").num_reg_images() == 4


def test_sparse_folder_without_a_model_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("pycolmap")
    (tmp_path / "model" / "0").mkdir(parents=True)
    (tmp_path / "model" / "0" / "cameras.bin").write_bytes(b"")
    args = [
        "--images",
        str(photos(tmp_path / "images")),
        "--sparse",
        str(tmp_path / "model"),
        "--out",
        str(tmp_path / "s"),
        "--min-views",
        "3",
    ]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert str(tmp_path / "model") in err and "sub-folders: 0" in err
    assert not (tmp_path / "s").exists()


# --------------------------------------------------------------------- real frames vs sensor poses


@pytest.mark.slow
def test_hololens_poses_agree_with_the_sensor(
    shared_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("pycolmap")
    scan = shared_dir / "data" / "hololens_mini" / "hololens000"
    if not scan.is_dir():
        pytest.skip(f"{scan} not present")
    K = read_cam_file(scan / "cams" / "00000000_cam.txt").intrinsic
    out = tmp_path / "scene"
    args = ["--images", str(scan / "blended_images"), "--out", str(out), "--matcher", "sequential"]
    assert main([*args, "--intrinsics", f"{K[0, 0]},{K[1, 1]},{K[0, 2]},{K[1, 2]}"]) == 0
    assert json.loads(capsys.readouterr().out)["images"] == 75
    names = (out / "source_images.txt").read_text().splitlines()
    ours = [read_cam_file(out / "cams" / f"{k:08d}_cam.txt").extrinsic for k in range(len(names))]
    sensor = [read_cam_file(scan / "cams" / f"{Path(n).stem}_cam.txt").extrinsic for n in names]
    centres = np.array([-e[:3, :3].T @ e[:3, 3] for e in ours])
    truth = np.array([-e[:3, :3].T @ e[:3, 3] for e in sensor])
    scale, rot, shift = similarity_align(centres, truth)
    residual = np.linalg.norm(scale * centres @ rot.T + shift - truth, axis=1)
    extent = np.linalg.norm(truth.max(0) - truth.min(0))
    # our world -> sensor world is rot, so the sensor-frame rotation of view k is R_k rot^T
    angles = [Rotation.from_matrix(e[:3, :3] @ rot.T @ g[:3, :3].T).magnitude() for e, g in zip(ours, sensor)]
    median_deg, rms_pct = (
        math.degrees(float(np.median(angles))),
        100 * math.sqrt(np.mean(residual**2)) / extent,
    )
    registered = len(names) / 75
    print(
        f"hololens000: {len(names)}/75 registered, rotation median {median_deg:.2f} deg, centre RMS {rms_pct:.2f} %"
    )
    assert registered >= 0.9
    assert median_deg < 2.0
    assert rms_pct < 5.0


def test_principal_point_is_refined_only_for_a_camera_many_photos_share() -> None:
    opts = SfMOptions()
    assert opts.refine_principal_point and refines_principal_point(opts, [10, 40])
    assert not refines_principal_point(opts, [40, 9])  # one camera with too few photos to pin it down
    assert not refines_principal_point(replace(opts, camera_mode="per-image"), [40])
    assert not refines_principal_point(replace(opts, intrinsics=(300.0, 300.0, 190.0, 120.0)), [40])
    assert not refines_principal_point(replace(opts, refine_principal_point=False), [40])


@pytest.mark.parametrize(
    ("flags", "peak", "refine"),
    [([], 0.002, True), (["--sift-peak-threshold", "0.0067", "--no-refine-principal-point"], 0.0067, False)],
)
def test_sfm_flags_reach_the_options(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, flags: list[str], peak: float, refine: bool
) -> None:
    seen: list[SfMOptions] = []

    def capture(
        pycolmap: object, images: Path, names: list[str], work: Path, opts: SfMOptions, progress: object
    ):
        seen.append(opts)
        raise SceneError("stop after the options")

    no_log = SimpleNamespace(logging=SimpleNamespace(minloglevel=0))
    monkeypatch.setattr(bridge, "load_pycolmap", lambda: no_log)
    monkeypatch.setattr(bridge, "run_sfm", capture)
    args = ["--images", str(photos(tmp_path / "images", count=5)), "--out", str(tmp_path / "s"), "--quiet"]
    assert main([*args, *flags]) == 2
    (opts,) = seen
    assert (opts.sift_peak_threshold, opts.refine_principal_point) == (peak, refine)


@pytest.mark.parametrize("value", ["0", "-0.002", "nan"])
def test_a_non_positive_sift_threshold_is_one_line(
    tmp_path: Path, value: str, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["--images", str(photos(tmp_path / "images", count=5)), "--out", str(tmp_path / "s")]
    assert main([*args, "--sift-peak-threshold", value]) == 2
    assert (
        f"--sift-peak-threshold must be > 0 (COLMAP's is 0.0067), got {float(value)}"
        in capsys.readouterr().err
    )
    assert not (tmp_path / "s").exists()


@pytest.mark.slow
def test_default_sfm_recovers_the_dtu_calibration(shared_dir: Path, tmp_path: Path) -> None:
    """The 10 DTU sample views (calibrated principal point 823, 619 at 1600x1200, not the centre): the default
    bundle adjustment finds it within 2 px and the focal length within 1.5 % (kept at the centre, COLMAP's
    default and ``--no-refine-principal-point``, it is 23 px off)."""
    pycolmap = pytest.importorskip("pycolmap")
    images = shared_dir / "data" / "dtu_scan24_mini" / "Rectified" / "scan24"
    if not images.is_dir():
        pytest.skip(f"{images} not present")
    truth = read_cam_file(shared_dir / "data" / "dtu_scan24_mini" / "Cameras" / "00000000_cam.txt").intrinsic
    out = tmp_path / "scene"
    assert main(["--images", str(images), "--out", str(out), "--min-views", "3", "--quiet"]) == 0
    model = pycolmap.Reconstruction(out / "sparse")  # the refined camera, before undistortion crops it
    assert model.num_reg_images() == 10 and len(model.cameras) == 1
    focal, cx, cy = next(iter(model.cameras.values())).params[:3]
    assert abs(cx - truth[0, 2]) < 2.0 and abs(cy - truth[1, 2]) < 2.0
    assert abs(focal / truth[0, 0] - 1) < 0.015


# --------------------------------------------------------------------------------- camera grouping


def info(name: str, size: tuple[int, int], exif: str | None = None, focal: float | None = None) -> PhotoInfo:
    return PhotoInfo(name, size, exif, focal)


def test_auto_groups_by_size_and_exif_camera() -> None:
    photos = [
        info("a.jpg", (400, 300)),
        info("b.jpg", (400, 300)),
        info("c.jpg", (320, 240)),
        info("d.jpg", (400, 300), "Make-Phone-4.2-400x300", 480.0),
        info("e.jpg", (400, 300), "Make-Phone-4.2-400x300", 480.02),  # same focal to 0.1 px
        info("f.jpg", (400, 300), "Make-Phone-6.0-400x300", 690.0),  # zoomed
        info("g.jpg", (400, 300)),
    ]
    groups = group_photos(photos, "auto")
    assert [g.names for g in groups] == [
        ("a.jpg", "b.jpg", "g.jpg"),
        ("d.jpg", "e.jpg"),
        ("c.jpg",),
        ("f.jpg",),
    ]
    line = describe_groups(groups, "auto")
    assert line.startswith("4 cameras for 7 photos (by image size and EXIF camera): 3 at 400x300; ")
    assert "2 at 400x300 (Make-Phone-4.2-400x300)" in line


def test_one_camera_line_and_modes() -> None:
    photos = [info(f"{k}.jpg", (384, 256)) for k in range(84)]
    assert (
        describe_groups(group_photos(photos, "auto"), "auto") == "1 camera for 84 photos (same size, no EXIF)"
    )
    assert len(group_photos(photos, "per-image")) == 84
    assert [len(g.names) for g in group_photos(photos, "single")] == [84]
    mixed = [*photos[:3], info("small.jpg", (307, 205))]
    with pytest.raises(SceneError, match=r"several \(384x256: 3, 307x205: 1\).*--camera-mode auto"):
        group_photos(mixed, "single")
    with pytest.raises(SceneError, match="choose one of auto, single, per-image"):
        group_photos(photos, "shared")


def test_feature_stage_gives_each_size_its_own_camera(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pycolmap = pytest.importorskip("pycolmap")
    images = tmp_path / "images"
    for k in range(4):
        size = (48, 64) if k % 2 else (60, 80)
        write_image(images / f"p{k}.jpg", texture(k, *size))
    args = [
        "--images",
        str(images),
        "--out",
        str(tmp_path / "s"),
        "--work",
        str(tmp_path / "work"),
        "--min-views",
        "4",
    ]
    assert main(args) == 2  # random textures do not map; the feature stage has run
    err = capsys.readouterr().err
    assert "2 cameras for 4 photos (by image size, no EXIF): 2 at 80x60; 2 at 64x48" in err
    with pycolmap.Database.open(tmp_path / "work" / "database.db") as db:
        cameras = {c.camera_id: (c.width, c.height) for c in db.read_all_cameras()}
        by_name = {im.name: cameras[im.camera_id] for im in db.read_all_images()}
    assert by_name == {"p0.jpg": (80, 60), "p1.jpg": (64, 48), "p2.jpg": (80, 60), "p3.jpg": (64, 48)}
    assert main([*args[:3], str(tmp_path / "s2"), "--single-camera", "--min-views", "4"]) == 2
    assert "--camera-mode single: one camera needs one image size" in capsys.readouterr().err


def test_exif_camera_and_zoom_get_their_own_cameras(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pycolmap = pytest.importorskip("pycolmap")
    image_module = pytest.importorskip("PIL.Image")
    images = tmp_path / "images"
    images.mkdir()
    for k, focal_35mm in enumerate([28, 28, 28, 50, 50, None]):
        photo = image_module.fromarray(texture(k, 60, 80))
        exif = image_module.Exif()
        if focal_35mm is not None:
            exif[0x010F], exif[0x0110] = "Acme", "Cam 1"  # make, model
            exif.get_ifd(0x8769)[0xA405] = focal_35mm  # focal length in 35 mm film
        photo.save(images / f"p{k}.jpg", exif=exif)
    args = [
        "--images",
        str(images),
        "--out",
        str(tmp_path / "s"),
        "--work",
        str(tmp_path / "work"),
        "--min-views",
        "4",
    ]
    assert main(args) == 2  # random textures do not map; the feature stage has run
    err = capsys.readouterr().err
    assert "3 cameras for 6 photos (by image size and EXIF camera): 3 at 80x60 (Acme-Cam 1-28" in err
    with pycolmap.Database.open(tmp_path / "work" / "database.db") as db:
        cameras = {c.camera_id: c for c in db.read_all_cameras()}
        by_name = {im.name: cameras[im.camera_id] for im in db.read_all_images()}
    assert len({c.camera_id for c in by_name.values()}) == 3
    assert by_name["p0.jpg"].camera_id == by_name["p2.jpg"].camera_id != by_name["p3.jpg"].camera_id
    # the EXIF focal length is the prior COLMAP refines: 35 mm-equivalent focal lengths are defined on the
    # 43.3 mm diagonal of a 36x24 mm frame, here 100 px
    assert by_name["p0.jpg"].has_prior_focal_length and by_name["p3.jpg"].has_prior_focal_length
    diagonal = math.hypot(80, 60) / math.hypot(36, 24)
    assert by_name["p0.jpg"].focal_length == pytest.approx(28 * diagonal, rel=1e-3)
    assert by_name["p3.jpg"].focal_length == pytest.approx(50 * diagonal, rel=1e-3)
    assert not by_name["p5.jpg"].has_prior_focal_length
