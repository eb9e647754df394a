"""Geometric-consistency fusion on an analytic scene (a unit sphere resting on the plane z = -1)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from mscvp_lit.evaluation import compare_to_reference
from mscvp_lit.evaluation.gt_depth import backproject_depth
from mscvp_lit.fusion import (
    FUSION_PRESETS,
    consistency_mask,
    fuse,
    fusibile_command,
    fusion_preset,
    read_dmb,
    reproject_source,
    write_gipuma_workspace,
)

FOCAL = 80.0
GROUND_Z = -1.0
GROUND_RADIUS = 2.5


def look_at(centre: np.ndarray, target: np.ndarray) -> np.ndarray:
    """World-to-camera [4,4] of a camera at ``centre`` looking at ``target`` (OpenCV axes)."""
    forward = (target - centre) / np.linalg.norm(target - centre)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    rotation = np.stack([right, down, forward])
    extrinsic = np.eye(4)
    extrinsic[:3, :3] = rotation
    extrinsic[:3, 3] = -rotation @ centre
    return extrinsic


def surface_distance(points: np.ndarray) -> np.ndarray:
    """Distance [N] of points to the scene surface (sphere of radius 1 at the origin, ground z = -1)."""
    sphere = np.abs(np.linalg.norm(points, axis=1) - 1.0)
    ground = np.abs(points[:, 2] - GROUND_Z)
    return np.minimum(sphere, ground)


def render_depth(intrinsic: np.ndarray, extrinsic: np.ndarray, height: int, width: int) -> np.ndarray:
    """Exact depth [H,W] (z in the camera) of the sphere + ground scene; 0 where a ray hits nothing."""
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float64)
    rays_cam = np.stack([xs, ys, np.ones_like(xs)], -1) @ np.linalg.inv(intrinsic).T  # z = 1
    rotation = extrinsic[:3, :3]
    centre = -rotation.T @ extrinsic[:3, 3]
    rays = rays_cam @ rotation  # world directions, camera z component 1 -> parameter = depth
    a = np.sum(rays * rays, -1)
    b = 2 * rays @ centre
    c = centre @ centre - 1.0
    disc = b * b - 4 * a * c
    t_sphere = np.where(disc >= 0, (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a), np.inf)
    t_sphere = np.where(t_sphere > 0, t_sphere, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_ground = (GROUND_Z - centre[2]) / rays[..., 2]
    hit = centre[:2] + np.nan_to_num(t_ground)[..., None] * rays[..., :2]
    on_disk = np.linalg.norm(hit, axis=-1) < GROUND_RADIUS
    t_ground = np.where((rays[..., 2] < 0) & (t_ground > 0) & on_disk, t_ground, np.inf)
    depth = np.minimum(t_sphere, t_ground)
    return np.where(np.isfinite(depth), depth, 0.0).astype(np.float32)


def make_scene(num_views: int = 6, height: int = 48, width: int = 64, step_deg: float = 25.0) -> dict:
    """Cameras on an arc around the sphere with exact depth maps, colours and pair lists."""
    intrinsic = np.array([[FOCAL, 0, width / 2], [0, FOCAL, height / 2], [0, 0, 1]], dtype=np.float64)
    azimuths = np.deg2rad(np.arange(num_views) * step_deg)
    extrinsics, depths, images = [], [], []
    for az in azimuths:
        centre = np.array([6.0 * np.cos(az), 6.0 * np.sin(az), 4.0])
        extrinsic = look_at(centre, np.array([0.0, 0.0, -0.3]))
        depth = render_depth(intrinsic, extrinsic, height, width)
        points = backproject_depth(depth, intrinsic, extrinsic).reshape(-1, 3)
        colour = np.zeros((height * width, 3), np.uint8)
        colour[(depth > 0).reshape(-1)] = (np.abs(np.sin(points * 3.0)) * 255).astype(np.uint8)
        extrinsics.append(extrinsic)
        depths.append(depth)
        images.append(colour.reshape(height, width, 3))
    pairs = [
        sorted((j for j in range(num_views) if j != i), key=lambda j, i=i: abs(j - i))
        for i in range(num_views)
    ]
    return {
        "depths": np.stack(depths),
        "confidences": np.ones((num_views, height, width), np.float32),
        "intrinsics": np.stack([intrinsic] * num_views),
        "extrinsics": np.stack(extrinsics),
        "images": np.stack(images),
        "pairs": pairs,
        # footprint of one pixel on the sphere (camera ~7 units away)
        "spacing": 7.0 / FOCAL,
    }


def visible_in(points: np.ndarray, scene: dict) -> np.ndarray:
    """Number of views [N] that see each point (inside the image and not occluded)."""
    count = np.zeros(len(points), np.int64)
    height, width = scene["depths"].shape[1:]
    for depth, k, e in zip(scene["depths"], scene["intrinsics"], scene["extrinsics"]):
        cam = points @ e[:3, :3].T + e[:3, 3]
        pix = cam @ k.T
        x = np.round(pix[:, 0] / pix[:, 2]).astype(np.int64)
        y = np.round(pix[:, 1] / pix[:, 2]).astype(np.int64)
        inside = (cam[:, 2] > 0) & (x >= 0) & (x < width) & (y >= 0) & (y < height)
        seen = np.zeros(len(points), bool)
        z = depth[y[inside], x[inside]]
        seen[inside] = np.abs(z - cam[inside, 2]) < 0.02 * cam[inside, 2]
        count += seen
    return count


def fuse_scene(scene: dict, **overrides) -> tuple[np.ndarray, np.ndarray]:
    kwargs = {"conf_threshold": 0.5, "reproj_px": 0.5, "rel_depth": 0.01, "min_views": 2, **overrides}
    return fuse(
        scene["depths"],
        scene["confidences"],
        scene["intrinsics"],
        scene["extrinsics"],
        scene["pairs"],
        scene["images"],
        **kwargs,
    )


@pytest.fixture(autouse=True)
def single_thread():
    """The tensors here are tiny: one intra-op thread avoids thread start-up and contention costs."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def scene() -> dict:
    return make_scene()


def test_perfect_depth_fuses_onto_the_surface_and_covers_it(scene: dict) -> None:
    points, colors = fuse_scene(scene, min_views=3)
    assert points.dtype == np.float32 and colors.dtype == np.uint8 and len(points) == len(colors)
    assert len(points) > 0.5 * (scene["depths"] > 0).sum()
    spacing = scene["spacing"]
    accuracy = float(surface_distance(points.astype(np.float64)).mean())
    assert accuracy < 0.05 * spacing
    # completeness against the scene sampled twice as densely as the depth maps
    dense_k = scene["intrinsics"].copy()
    dense_k[:, :2] *= 2
    reference = np.concatenate(
        [backproject_depth(render_depth(k, e, 96, 128), k, e) for k, e in zip(dense_k, scene["extrinsics"])]
    )
    reference = reference[visible_in(reference, scene) >= 4]  # a reference view and 3 agreeing sources
    metrics = compare_to_reference(points, reference)
    assert metrics["acc"] < 0.5 * spacing
    assert metrics["comp"] < 0.5 * spacing


def test_colours_come_from_the_reference_view(scene: dict) -> None:
    num_views = len(scene["pairs"])
    flat = np.zeros_like(scene["images"])
    for v in range(num_views):
        flat[v] = (10 + 40 * v, 255 - 40 * v, 7 * v)
    points, colors = fuse_scene({**scene, "images": flat})
    tensors = [torch.from_numpy(scene[k]) for k in ("depths", "confidences", "intrinsics", "extrinsics")]
    for v in range(num_views):
        keep, _ = consistency_mask(*tensors, v, scene["pairs"][v], 0.5, [(0.5, 0.01, 2)])
        assert int((colors == flat[v, 0, 0]).all(axis=1).sum()) == int(keep.sum()) > 0
    assert len(points) == len(colors)


def test_round_trip_of_exact_depth_has_subpixel_error(scene: dict) -> None:
    d = torch.from_numpy(scene["depths"])
    k = torch.from_numpy(scene["intrinsics"])
    e = torch.from_numpy(scene["extrinsics"])
    error, depth_reprojected, valid = reproject_source(d[0], k[0], e[0], d[1], k[1], e[1])
    assert valid.sum() > 0.7 * (d[0] > 0).sum()
    # away from occlusion boundaries the round trip is exact up to bilinear interpolation
    rel = (depth_reprojected - d[0]).abs() / d[0].clamp_min(1e-6)
    good = valid & (rel < 1e-3)
    assert good.float().sum() > 0.8 * valid.float().sum()
    assert float(error[good].median()) < 0.05


def test_corrupted_view_is_rejected(scene: dict) -> None:
    corrupted = {**scene, "depths": scene["depths"].copy()}
    bad = 2
    corrupted["depths"][bad] *= 1.05
    tensors = {
        k: torch.from_numpy(corrupted[k]) for k in ("depths", "confidences", "intrinsics", "extrinsics")
    }
    rules = [(0.5, 0.01, 3)]
    keep_bad, _ = consistency_mask(
        tensors["depths"],
        tensors["confidences"],
        tensors["intrinsics"],
        tensors["extrinsics"],
        bad,
        corrupted["pairs"][bad],
        0.5,
        rules,
    )
    assert not bool(keep_bad.any())
    keep_good, _ = consistency_mask(
        tensors["depths"],
        tensors["confidences"],
        tensors["intrinsics"],
        tensors["extrinsics"],
        0,
        corrupted["pairs"][0],
        0.5,
        rules,
    )
    assert keep_good.sum() > 0.3 * (tensors["depths"][0] > 0).sum()
    # the good views' clouds stay on the surface: the corrupted depths are neither kept nor averaged in
    points, _ = fuse_scene(corrupted, min_views=3)
    assert float(surface_distance(points.astype(np.float64)).max()) < 0.2 * scene["spacing"]


def test_confidence_and_view_count_thresholds(scene: dict) -> None:
    low = {**scene, "confidences": scene["confidences"].copy()}
    low["confidences"][:, :, : low["confidences"].shape[2] // 2] = 0.3
    full, _ = fuse_scene(scene)
    half, _ = fuse_scene(low)
    assert 0 < len(half) < len(full)
    none, _ = fuse_scene(scene, min_views=len(scene["pairs"]))  # more sources than any view has
    assert len(none) == 0
    strict, _ = fuse_scene(scene, reproj_px=0.5, min_views=3)
    loose, _ = fuse_scene(scene, reproj_px=1.0, min_views=3)
    assert len(strict) <= len(loose)


def test_numpy_and_torch_inputs_agree(scene: dict) -> None:
    as_numpy = fuse_scene(scene)
    as_torch = fuse_scene(
        {
            **scene,
            **{
                k: torch.from_numpy(scene[k])
                for k in ("depths", "confidences", "intrinsics", "extrinsics", "images")
            },
        }
    )
    np.testing.assert_array_equal(as_numpy[0], as_torch[0])
    np.testing.assert_array_equal(as_numpy[1], as_torch[1])


def test_presets_and_dynamic_rules(scene: dict) -> None:
    assert FUSION_PRESETS["cvp"].as_kwargs() == {
        "conf_threshold": 0.9,
        "reproj_px": 0.5,
        "rel_depth": 0.01,
        "min_views": 3,
    }
    assert FUSION_PRESETS["mvsnet"].as_kwargs() == {
        "conf_threshold": 0.8,
        "reproj_px": 1.0,
        "rel_depth": 0.01,
        "min_views": 3,
    }
    dynamic = fusion_preset("dynamic")
    assert dynamic.min_views == tuple(range(2, 11)) and dynamic.reproj_px[0] == 0.5
    points, _ = fuse_scene(scene, **dynamic.as_kwargs())
    two_views, _ = fuse_scene(scene, conf_threshold=0.8, reproj_px=0.5, rel_depth=2 / 1300, min_views=2)
    assert len(points) >= len(two_views) > 0
    assert float(surface_distance(points.astype(np.float64)).mean()) < 0.05 * scene["spacing"]
    with pytest.raises(ValueError, match="unknown fusion preset"):
        fusion_preset("gipuma")


def test_bad_input_is_reported(scene: dict) -> None:
    with pytest.raises(ValueError, match="pairs"):
        fuse_scene({**scene, "pairs": scene["pairs"][:-1]})
    with pytest.raises(ValueError, match="source index"):
        fuse_scene({**scene, "pairs": [[99]] * len(scene["pairs"])})
    with pytest.raises(ValueError, match="differ in length"):
        fuse_scene(scene, reproj_px=(0.5, 1.0), rel_depth=(0.01,), min_views=(2, 3))
    with pytest.raises(ValueError, match="images"):
        fuse_scene({**scene, "images": scene["images"][:, :10]})


def test_gipuma_workspace(tmp_path: Path, scene: dict) -> None:
    names = [f"{v:08d}.png" for v in range(len(scene["pairs"]))]
    conf = scene["confidences"].copy()
    conf[0, :5] = 0.1
    root = write_gipuma_workspace(
        tmp_path / "ws",
        names,
        scene["depths"],
        conf,
        scene["intrinsics"],
        scene["extrinsics"],
        scene["images"],
        conf_threshold=0.5,
    )
    depth = read_dmb(root / "2333__00000000" / "disp.dmb")
    np.testing.assert_array_equal(depth[5:], scene["depths"][0][5:])
    assert (depth[:5] == 0).all()
    normals = read_dmb(root / "2333__00000000" / "normals.dmb")
    assert normals.shape == (*depth.shape, 3)
    # the projection matrix maps a back-projected pixel onto itself
    projection = np.loadtxt(root / "cams" / "00000000.png.P")
    y, x = 30, 40
    world = backproject_depth(scene["depths"][0], scene["intrinsics"][0], scene["extrinsics"][0])
    index = np.flatnonzero(scene["depths"][0].reshape(-1) > 0).tolist().index(y * depth.shape[1] + x)
    pixel = projection @ np.r_[world[index], 1.0]
    np.testing.assert_allclose(pixel[:2] / pixel[2], [x, y], atol=1e-4)
    assert (root / "images" / "00000000.png").is_file()
    command = fusibile_command(root)
    assert command[0] == "fusibile" and "--disp_thresh=0.13" in command


@pytest.mark.slow
def test_full_resolution_fusion_speed() -> None:
    """Three 1600x1184 views fuse in a bounded time on CPU."""
    import time

    full = make_scene(num_views=3, height=1184, width=1600, step_deg=10.0)
    full["intrinsics"][:, :2, :2] *= 25
    full["depths"] = np.stack(
        [render_depth(k, e, 1184, 1600) for k, e in zip(full["intrinsics"], full["extrinsics"])]
    )
    start = time.process_time()
    points, _ = fuse_scene(full)
    assert time.process_time() - start < 60  # CPU seconds, single-threaded here
    assert len(points) > 1_000_000


def test_real_sensor_depth_is_mutually_consistent(shared_dir: Path) -> None:
    """HoloLens sensor depth (mm, real poses): most valid pixels pass the check, on the GT surface."""
    from mscvp_lit.formats import read_cam_file, read_pair_file, read_pfm

    root = shared_dir / "data" / "hololens_mini" / "hololens000"
    if not root.is_dir():
        pytest.skip(f"{root} not present")
    pairs = read_pair_file(root / "cams" / "pair.txt")
    ids = sorted(pairs)[:6]
    depths = np.stack([read_pfm(root / "rendered_depth_maps" / f"{v:08d}.pfm") for v in ids])
    cams = [read_cam_file(root / "cams" / f"{v:08d}_cam.txt") for v in ids]
    intrinsics = np.stack([c.intrinsic for c in cams])
    extrinsics = np.stack([c.extrinsic for c in cams])
    position = {v: i for i, v in enumerate(ids)}
    sources = [[position[s] for s, _ in pairs[v] if s in position] for v in ids]
    points, _ = fuse(
        depths,
        np.ones_like(depths),
        intrinsics,
        extrinsics,
        sources,
        None,
        **fusion_preset("mvsnet").as_kwargs() | {"min_views": 2},
    )
    valid = int((depths > 0).sum())
    assert len(points) > 0.5 * valid
    reference = np.concatenate(
        [backproject_depth(d, k, e) for d, k, e in zip(depths, intrinsics, extrinsics)]
    )
    assert compare_to_reference(points, reference)["acc"] < 5.0  # mm
