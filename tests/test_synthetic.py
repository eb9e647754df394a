"""Synthetic scene generator: determinism, exact depth, multi-view consistency, ground-truth files."""

from __future__ import annotations

import importlib
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import scipy.io
import trimesh
from scipy.io.matlab import _mio5 as scipy_mio5
from scipy.spatial import cKDTree

from mscvp_lit.data.synthetic import SyntheticParams, ensure_generated, generate
from mscvp_lit.data.synthetic.__main__ import main as cli_main
from mscvp_lit.data.synthetic.render import camera_arc, pixel_rays
from mscvp_lit.data.synthetic.scene import Sphere, cast_rays, random_scene
from mscvp_lit.formats import read_cam_file, read_image, read_pair_file, read_pfm, read_scan_list
from pose_check import depth_agreement

SMALL = SyntheticParams(
    num_scenes=2, num_views=10, num_lights=4, height=64, width=80, seed=3, layouts=("dtu", "blendedmvs")
)


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return generate(tmp_path_factory.mktemp("syn") / "out", SMALL)


def _view(root: Path, view: int, scan: str = "scan1", light: int = 3):
    cam = read_cam_file(root / "dtu_train" / "Cameras" / f"{view:08d}_cam.txt")
    image = read_image(
        root / "dtu_train" / "Rectified" / f"{scan}_train" / f"rect_{view + 1:03d}_{light}_r5000.png"
    )
    depth = read_pfm(root / "dtu_train" / "Depths" / f"{scan}_train" / f"depth_map_{view:04d}.pfm")
    return cam, image, depth


def test_layout_files(small: Path) -> None:
    train, test, bmvs = small / "dtu_train", small / "dtu_test", small / "blendedmvs"
    assert len(read_pair_file(train / "Cameras" / "pair.txt")) == 10
    for scan in ("scan1", "scan2"):
        assert len(list((train / "Rectified" / f"{scan}_train").glob("rect_*_r5000.png"))) == 10 * 4
        assert len(list((test / "Rectified" / scan).glob("rect_*_3_r5000.png"))) == 10
        assert (bmvs / scan / "blended_images" / "00000005_masked.jpg").is_file()
        assert read_cam_file(bmvs / scan / "cams" / "00000000_cam.txt").depth_num == 128
    assert read_scan_list(bmvs / "training_list.txt") == ["scan1"]
    assert read_scan_list(bmvs / "validation_list.txt") == ["scan2"]
    assert not list(small.parent.glob("*.partial"))


def test_generation_is_deterministic(tmp_path: Path) -> None:
    tiny = SyntheticParams(num_scenes=1, num_views=3, num_lights=4, height=24, width=32, seed=5)
    first, again = generate(tmp_path / "first", tiny), generate(tmp_path / "again", tiny)
    files = sorted(p.relative_to(first) for p in first.rglob("*") if p.is_file())
    assert len(files) > 20
    assert files == sorted(p.relative_to(again) for p in again.rglob("*") if p.is_file())
    for rel in files:
        assert (again / rel).read_bytes() == (first / rel).read_bytes(), rel
    other = generate(tmp_path / "other", SyntheticParams(**{**tiny.__dict__, "seed": 6}))
    rel = Path("dtu_train/Rectified/scan1_train/rect_001_3_r5000.png")
    assert (other / rel).read_bytes() != (first / rel).read_bytes()


def test_dtu_like_cameras_and_depth(small: Path) -> None:
    cam, _image, depth = _view(small, 0)
    assert cam.depth_range() == (425.0, 1065.0)
    for view in range(10):
        depth = _view(small, view)[2]
        assert depth.shape == (64, 80)
        assert depth.min() > 425.0 and depth.max() < 1065.0  # every ray closes inside the DTU range
    centre = -cam.extrinsic[:3, :3].T @ cam.extrinsic[:3, 3]
    assert np.linalg.norm(centre) == pytest.approx(650.0)


def test_ray_cast_depth_is_exact() -> None:
    scene = random_scene(7)
    sphere = next(p for p in scene.primitives if isinstance(p, Sphere))
    camera = camera_arc(4, 64, 80)[1]
    origin = camera.centre
    direction_world = sphere.centre - origin
    dist = np.linalg.norm(direction_world)
    cam_dir = camera.extrinsic[:3, :3] @ direction_world
    ray = direction_world / cam_dir[2]  # unit camera z
    hits = cast_rays(scene, origin, ray[None])
    expected = (dist - sphere.radius) * cam_dir[2] / dist
    if hits.surface[0] == scene.primitives.index(sphere) + 2:  # not hidden behind another primitive
        assert hits.depth[0] == pytest.approx(expected, rel=1e-9)
    # every pixel ray has unit camera z, so the ray parameter is the z-depth
    _, dirs = pixel_rays(camera)
    np.testing.assert_allclose((dirs @ camera.extrinsic[:3, :3].T)[:, 2], 1.0)


def test_views_agree_geometrically(small: Path) -> None:
    pairs = read_pair_file(small / "dtu_train" / "Cameras" / "pair.txt")
    for ref in (0, 4):
        src = pairs[ref][0][0]
        cam_r, _, depth_r = _view(small, ref, "scan2")
        cam_s, _, depth_s = _view(small, src, "scan2")
        frac, count = depth_agreement(
            depth_r, cam_r.intrinsic, cam_r.extrinsic, depth_s, cam_s.intrinsic, cam_s.extrinsic
        )
        assert count > 0.7 * depth_r.size
        assert frac > 0.9, (ref, src, frac)  # the rest is occluded in the source
        # a wrong pose convention must fail the same check
        wrong, _ = depth_agreement(
            depth_r,
            cam_r.intrinsic,
            np.linalg.inv(cam_r.extrinsic),
            depth_s,
            cam_s.intrinsic,
            cam_s.extrinsic,
        )
        assert wrong < 0.5


def _warp_source(depth_r, cam_r, cam_s, image_s, depth_s) -> tuple[np.ndarray, np.ndarray]:
    """Bilinearly sample the source at the projections of the reference pixels; mask: inside and not
    occluded in the source."""
    height, width = depth_r.shape
    v, u = np.mgrid[0:height, 0:width]
    pix = np.stack([u.ravel(), v.ravel(), np.ones(u.size)])
    cam_pts = np.linalg.inv(cam_r.intrinsic) @ pix * depth_r.ravel()
    world = np.linalg.inv(cam_r.extrinsic) @ np.vstack([cam_pts, np.ones(u.size)])
    src = (cam_s.extrinsic @ world)[:3]
    proj = cam_s.intrinsic @ src
    map_x = (proj[0] / proj[2]).reshape(height, width).astype(np.float32)
    map_y = (proj[1] / proj[2]).reshape(height, width).astype(np.float32)
    warped = cv2.remap(image_s, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    z_src = cv2.remap(depth_s, map_x, map_y, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT)
    ok = (np.abs(z_src - src[2].reshape(height, width)) < 0.01 * z_src) & (z_src > 0)
    return warped, ok


def test_textures_make_matching_possible(small: Path) -> None:
    """Warping a source through the true depth matches the reference far better than through a depth
    that is off by 3 %, and the images carry texture at the pixel scale."""
    cam_r, image_r, depth_r = _view(small, 0)
    src = read_pair_file(small / "dtu_train" / "Cameras" / "pair.txt")[0][0][0]
    cam_s, image_s, depth_s = _view(small, src)
    _, visible = _warp_source(depth_r, cam_r, cam_s, image_s, depth_s)
    assert visible.mean() > 0.8
    errors = {}
    for factor in (1.0, 0.97, 1.03):
        warped, _ = _warp_source(depth_r * factor, cam_r, cam_s, image_s, depth_s)
        errors[factor] = float(np.abs(warped - image_r)[visible].mean())
    assert errors[1.0] < 0.6 * min(errors[0.97], errors[1.03]), errors
    grad = np.abs(np.diff(image_r.mean(axis=2), axis=1))
    assert np.median(grad) > 0.01 and image_r.std() > 0.1


def test_lights_change_shading_not_geometry(small: Path) -> None:
    images = [_view(small, 2, light=light)[1] for light in range(4)]
    assert min(np.abs(images[0] - images[k]).mean() for k in range(1, 4)) > 0.01
    corr = np.corrcoef(images[0].mean(axis=2).ravel(), images[3].mean(axis=2).ravel())[0, 1]
    assert corr > 0.6


def test_dtu_point_cloud_ground_truth(small: Path) -> None:
    gt = small / "dtu_gt"
    points = np.asarray(trimesh.load(gt / "Points" / "stl" / "stl002_total.ply").vertices)
    assert points.shape[0] > 2000
    obs = scipy.io.loadmat(gt / "ObsMask" / "ObsMask2_10.mat")
    mask, bb, res = obs["ObsMask"], obs["BB"], float(obs["Res"].squeeze())
    assert mask.ndim == 3 and bb.shape == (2, 3) and res > 0
    idx = np.rint((points - bb[0]) / res).astype(int)
    assert (idx >= 0).all() and (idx < np.array(mask.shape)).all()
    assert mask[idx[:, 0], idx[:, 1], idx[:, 2]].all()
    plane = scipy.io.loadmat(gt / "ObsMask" / "Plane2.mat")["P"]
    assert plane.shape == (4, 1)
    above = np.hstack([points, np.ones((len(points), 1))]) @ plane
    assert (above > 0).mean() > 0.99
    # the depth maps' surfaces (apart from the backdrop) lie on the reference points
    cam, _, depth = _view(small, 0, "scan2")
    v, u = np.mgrid[0:64, 0:80]
    pix = np.stack([u.ravel(), v.ravel(), np.ones(u.size)])
    world = (
        np.linalg.inv(cam.extrinsic)
        @ np.vstack([np.linalg.inv(cam.intrinsic) @ pix * depth.ravel(), np.ones(u.size)])
    )[:3].T
    inside = np.all((world > bb[0] + 3 * res) & (world < bb[1] - 3 * res), axis=1)
    dist, _ = cKDTree(points).query(world[inside])
    assert inside.sum() > 0.3 * u.size
    assert np.median(dist) < 2.0


def test_cache_is_reused_and_interrupted_generation_leaves_nothing(tmp_path: Path, monkeypatch) -> None:
    params = SyntheticParams(num_scenes=1, num_views=3, num_lights=4, height=16, width=20)
    first = ensure_generated(tmp_path, params)
    assert first == tmp_path / params.digest()
    stamp = (first / "params.json").stat().st_mtime_ns
    assert ensure_generated(tmp_path, params) == first
    assert (first / "params.json").stat().st_mtime_ns == stamp

    def broken(root: Path, p: SyntheticParams) -> None:
        (root / "half.txt").write_text("x")
        raise KeyboardInterrupt

    generate_module = importlib.import_module("mscvp_lit.data.synthetic.generate")
    with pytest.raises(ValueError, match="generated with other parameters"):
        ensure_generated(
            tmp_path,
            SyntheticParams(num_scenes=1, num_views=3, num_lights=5, height=16, width=20),
            first.name,
        )
    monkeypatch.setattr(generate_module, "_generate_into", broken)
    other = SyntheticParams(num_scenes=2, num_views=3, num_lights=4, height=16, width=20)
    with pytest.raises(KeyboardInterrupt):
        ensure_generated(tmp_path, other)
    assert sorted(p.name for p in tmp_path.iterdir()) == [params.digest()]


def test_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cli"
    args = [
        "--out",
        str(out),
        "--scenes",
        "1",
        "--layout",
        "blendedmvs",
        "--views",
        "3",
        "--height",
        "16",
        "--width",
        "20",
    ]
    assert cli_main(args) == 0
    assert (out / "blendedmvs" / "scan1" / "cams" / "pair.txt").is_file()
    assert not (out / "dtu_train").exists()
    assert cli_main(args) == 2
    assert "already exists" in capsys.readouterr().err
    assert cli_main(["--out", str(tmp_path / "x"), "--scenes", "0"]) == 2


@pytest.mark.slow
def test_default_generation_is_fast(tmp_path: Path) -> None:
    start = time.perf_counter()
    generate(tmp_path / "default", SyntheticParams())
    assert time.perf_counter() - start < 20.0


def _plane_sweep_depth(small: Path, ref: int, num_sources: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Winner-take-all plane sweep (5x5 SAD) over 128 fronto-parallel planes in 425..1065 mm."""
    cam_r, image_r, depth_r = _view(small, ref)
    pairs = read_pair_file(small / "dtu_train" / "Cameras" / "pair.txt")
    sources = [_view(small, src) for src, _ in pairs[ref][:num_sources]]
    planes = np.linspace(425.0, 1065.0, 128)
    height, width = depth_r.shape
    v, u = np.mgrid[0:height, 0:width]
    rays = np.linalg.inv(cam_r.intrinsic) @ np.stack([u.ravel(), v.ravel(), np.ones(u.size)])
    cost = np.zeros((planes.size, height, width), np.float32)
    for index, plane in enumerate(planes):
        world = np.linalg.inv(cam_r.extrinsic) @ np.vstack([rays * plane, np.ones(u.size)])
        for cam_s, image_s, _ in sources:
            proj = cam_s.intrinsic @ (cam_s.extrinsic @ world)[:3]
            map_x = (proj[0] / proj[2]).reshape(height, width).astype(np.float32)
            map_y = (proj[1] / proj[2]).reshape(height, width).astype(np.float32)
            warped = cv2.remap(image_s, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            cost[index] += cv2.blur(np.abs(warped - image_r).mean(axis=2), (5, 5))
    return planes[cost.argmin(axis=0)], depth_r


def test_plane_sweep_stereo_recovers_the_depth(small: Path) -> None:
    """Without any learning, photometric matching finds the true depth for most pixels: the scenes
    are matchable, so a network has something to learn."""
    estimate, truth = _plane_sweep_depth(small, ref=2)
    error = np.abs(estimate - truth)
    assert (error < 15.0).mean() > 0.6, float((error < 15.0).mean())
    assert np.median(error) < 10.0


def test_ground_truth_mat_files_do_not_record_the_time(tmp_path: Path, monkeypatch) -> None:
    """scipy writes the creation time into a MAT file's header; the generator must not, or two
    generations a second apart differ (test_generation_is_deterministic would then fail at random)."""
    tiny = SyntheticParams(num_scenes=1, num_views=3, num_lights=4, height=24, width=32, seed=5)
    monkeypatch.setattr(scipy_mio5.time, "asctime", lambda: "Mon Jan  1 00:00:00 2001")
    first = generate(tmp_path / "first", tiny)
    monkeypatch.setattr(scipy_mio5.time, "asctime", lambda: "Tue Jan  2 00:00:01 2001")
    again = generate(tmp_path / "again", tiny)
    mats = sorted(p.relative_to(first) for p in first.rglob("*.mat"))
    assert mats
    for rel in mats:
        assert (again / rel).read_bytes() == (first / rel).read_bytes(), rel
