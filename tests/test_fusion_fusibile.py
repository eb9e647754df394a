"""The fusibile preset against a plain per-pixel restatement of fusibile's rule on an analytic scene.

Scene: five cameras on an arc look at a tilted disk (depth 0 off the disk). View 3 carries a small depth
bias on its left half (a few tenths of the disparity threshold, so the threshold decides), view 4 is
noisy (an outlier), some pixels have low probability, and view 2's principal point is shifted so that
fusibile's "first view's K for all" matters.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from mscvp_lit.fusion import (
    FUSION_PRESETS,
    FusibileSettings,
    fuse,
    fuse_fusibile,
    fusion_preset,
)
from mscvp_lit.fusion.inputs import prepare_inputs

HEIGHT, WIDTH, FOCAL = 24, 32, 30.0
PLANE_NORMAL = np.array([0.25, -0.15, 1.0]) / np.linalg.norm([0.25, -0.15, 1.0])
PLANE_POINT = np.array([0.1, 0.2, 0.5])
DISK_RADIUS = 3.6


def look_at(centre: np.ndarray, target: np.ndarray) -> np.ndarray:
    """World-to-camera [4,4] (OpenCV axes) of a camera at ``centre`` looking at ``target``."""
    forward = (target - centre) / np.linalg.norm(target - centre)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    rotation = np.stack([right, np.cross(forward, right), forward])
    extrinsic = np.eye(4)
    extrinsic[:3, :3] = rotation
    extrinsic[:3, 3] = -rotation @ centre
    return extrinsic


def plane_depth(intrinsic: np.ndarray, extrinsic: np.ndarray) -> np.ndarray:
    """Exact depth [H,W] of the disk; 0 where the ray misses it."""
    ys, xs = np.mgrid[0:HEIGHT, 0:WIDTH].astype(np.float64)
    rays = np.stack([xs, ys, np.ones_like(xs)], -1) @ np.linalg.inv(intrinsic).T @ extrinsic[:3, :3]
    centre = -extrinsic[:3, :3].T @ extrinsic[:3, 3]
    depth = (PLANE_NORMAL @ (PLANE_POINT - centre)) / (rays @ PLANE_NORMAL)  # ray z-component 1 in camera
    hit = centre + depth[..., None] * rays
    on_disk = np.linalg.norm(hit - PLANE_POINT, axis=-1) < DISK_RADIUS
    return np.where(on_disk & (depth > 0), depth, 0.0).astype(np.float32)


def make_scene(seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    intrinsics, extrinsics, depths = [], [], []
    for v, azimuth in enumerate(np.deg2rad([0.0, 20.0, 40.0, 60.0, 80.0])):
        intrinsic = np.array([[FOCAL, 0, WIDTH / 2], [0, 0.97 * FOCAL, HEIGHT / 2], [0, 0, 1]])
        if v == 2:
            intrinsic[0, 2] += 0.4
        centre = np.array([4.5 * np.cos(azimuth), 4.5 * np.sin(azimuth), 4.0])
        extrinsic = look_at(centre, PLANE_POINT)
        intrinsics.append(intrinsic)
        extrinsics.append(extrinsic)
        depths.append(plane_depth(intrinsic, extrinsic))
    depth = np.stack(depths)
    depth[3, :, : WIDTH // 2] *= 1.004
    depth[4] *= 1 + 0.05 * rng.standard_normal((HEIGHT, WIDTH)).astype(np.float32)
    confidences = np.where(rng.random(depth.shape) < 0.1, 0.5, 0.95).astype(np.float32)
    return {
        "depths": depth,
        "confidences": confidences,
        "intrinsics": np.stack(intrinsics),
        "extrinsics": np.stack(extrinsics),
        "images": rng.integers(0, 256, (len(depths), HEIGHT, WIDTH, 3), dtype=np.uint8),
    }


def restated_fusibile(
    scene: dict, conf_threshold, disp_threshold, min_views, shared_intrinsics, image_rows=None
):
    """fusibile's rule, pixel by pixel in float64 Python (the test's independent statement of it), over
    the depth maps' own rows (``image_rows`` None; taller images: test_image_rows_...).

    Returns kept [V,H,W] bool, points [N,3], colors [N,3] (reference-major, row-major order)."""
    assert image_rows is None
    depths = np.where(scene["confidences"] >= conf_threshold, scene["depths"], 0).astype(np.float64)
    images = scene["images"].astype(np.float64)
    num_views, height, width = depths.shape
    ks = [scene["intrinsics"][0 if shared_intrinsics else v] for v in range(num_views)]
    projections = [ks[v] @ scene["extrinsics"][v][:3, :4] for v in range(num_views)]
    inverses = [np.linalg.inv(p[:, :3]) for p in projections]
    centres = [-m @ p[:, 3] for m, p in zip(inverses, projections)]

    def backproject(view, x, y, d):
        return inverses[view] @ (d * np.array([x, y, 1.0]) - projections[view][:, 3])

    def sample(image, x, y):
        x0, y0 = math.floor(x), math.floor(y)
        ax, ay = x - x0, y - y0
        x1, y1 = min(x0 + 1, width - 1), min(y0 + 1, height - 1)
        top = (1 - ax) * image[y0, x0] + ax * image[y0, x1]
        return (1 - ay) * top + ay * ((1 - ax) * image[y1, x0] + ax * image[y1, x1])

    used = np.zeros(depths.shape, bool)
    kept = np.zeros(depths.shape, bool)
    points, colors = [], []
    for ref in range(num_views):
        for y in range(height):
            for x in range(width):
                if used[ref, y, x]:
                    continue
                point = backproject(ref, x, y, depths[ref, y, x])
                total, color, hits = point.copy(), images[ref, y, x].copy(), []
                for src in range(num_views):
                    if src == ref:
                        continue
                    u, v, z = projections[src] @ np.append(point, 1.0)
                    if z == 0 or not (0 <= u / z < width and 0 <= v / z < height):
                        continue
                    u, v = u / z, v / z
                    d_src = sample(depths[src], u, v)
                    fb = ks[ref][0, 0] * np.linalg.norm(centres[ref] - centres[src])
                    if d_src == 0 or not abs(fb / z - fb / d_src) < disp_threshold:
                        continue
                    total += backproject(src, int(u), int(v), d_src)
                    color += sample(images[src], u, v)
                    hits.append((src, int(v), int(u)))
                if len(hits) < min_views:
                    continue
                for src, v, u in hits:
                    used[src, v, u] = True
                mean = (total / (len(hits) + 1)).astype(np.float32)
                if np.all(mean != 0):
                    kept[ref, y, x] = True
                    points.append(mean)
                    colors.append(np.floor(color / (len(hits) + 1)))
    return kept, np.array(points).reshape(-1, 3), np.array(colors).reshape(-1, 3)


def run_preset(scene: dict, **overrides) -> tuple[np.ndarray, np.ndarray]:
    return fuse(
        scene["depths"],
        scene["confidences"],
        scene["intrinsics"],
        scene["extrinsics"],
        None,
        scene["images"],
        preset="fusibile",
        **overrides,
    )


@pytest.fixture(scope="module")
def scene() -> dict:
    return make_scene()


@pytest.fixture(autouse=True)
def single_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.mark.parametrize(
    "overrides",
    [
        {},
        {"disp_threshold": 0.05},
        {"disp_threshold": 0.5, "min_views": 2},
        {"min_views": 4},
        {"conf_threshold": 0.4},
        {"shared_intrinsics": False},
    ],
    ids=["paper", "disp0.05", "disp0.5-min2", "min4", "conf0.4", "own-K"],
)
def test_matches_the_restated_rule(scene: dict, overrides: dict) -> None:
    settings = fusion_preset("fusibile").with_overrides(**overrides)
    kept, points, colors = restated_fusibile(scene, **settings.as_kwargs())
    result = fuse_fusibile(prepare_inputs(**scene), settings)
    assert 0 < kept.sum() < (scene["depths"] > 0).sum()
    np.testing.assert_array_equal(result.kept.numpy(), kept)
    np.testing.assert_allclose(result.points, points, rtol=0, atol=1e-5)
    diff = np.abs(result.colors.astype(int) - colors)
    assert diff.max() <= 1 and (diff == 0).mean() > 0.99  # truncation of equal means may flip by one
    # the public entry point gives the same cloud
    public_points, public_colors = run_preset(scene, **overrides)
    np.testing.assert_array_equal(public_points, result.points)
    np.testing.assert_array_equal(public_colors, result.colors)


def test_scene_exercises_every_part_of_the_rule(scene: dict) -> None:
    settings = fusion_preset("fusibile")
    result = fuse_fusibile(prepare_inputs(**scene), settings)
    assert bool(result.skipped.any())  # pixels used by an earlier reference are not tried again
    assert not bool((result.kept & result.skipped).any())
    assert result.kept[4].sum() < 0.1 * result.kept[1].sum() + 1  # the noisy view rarely agrees
    counts = {}
    for key, value in {"disp_threshold": (0.05, 0.5), "min_views": (2, 4)}.items():
        counts[key] = [len(run_preset(scene, **{key: v})[0]) for v in value]
    default = len(run_preset(scene)[0])
    assert len({default, *counts["disp_threshold"]}) == 3 and len({default, *counts["min_views"]}) == 3
    own_k = run_preset(scene, shared_intrinsics=False)[0]
    assert not np.array_equal(own_k, run_preset(scene)[0])


def test_preset_values_and_explicit_overrides(scene: dict) -> None:
    assert FUSION_PRESETS["fusibile"].as_kwargs() == {
        "conf_threshold": 0.8,
        "disp_threshold": 0.13,
        "min_views": 3,
        "shared_intrinsics": True,
        "image_rows": None,
    }
    explicit = run_preset(scene, conf_threshold=0.8, disp_threshold=0.13, min_views=3)
    np.testing.assert_array_equal(explicit[0], run_preset(scene)[0])
    # the geometric presets keep their method; the same keyword overrides them
    geometric = fuse(**scene, pairs=[[j for j in range(5) if j != i] for i in range(5)], preset="mvsnet")
    looser = fuse(
        **scene, pairs=[[j for j in range(5) if j != i] for i in range(5)], preset="mvsnet", min_views=2
    )
    assert 0 < len(geometric[0]) < len(looser[0])


def test_image_rows_repeat_the_last_depth_row_as_fusibile_reads_taller_images(scene: dict) -> None:
    """image_rows: the released depthfusion.py hands fusibile 1600x1200 images with 1600x1184 depth maps;
    the rows below the depth map read its last row (clamped texture), as references and as sources."""
    extra = 3
    taller = {
        key: np.concatenate([value, np.repeat(value[:, -1:], extra, axis=1)], axis=1)
        if key in ("depths", "confidences", "images")
        else value
        for key, value in scene.items()
    }
    expected = fuse(**taller, pairs=None, preset="fusibile")
    got = fuse(**scene, pairs=None, preset="fusibile", image_rows=HEIGHT + extra)
    np.testing.assert_array_equal(got[0], expected[0])
    np.testing.assert_array_equal(got[1], expected[1])
    assert len(got[0]) > len(run_preset(scene)[0])  # the repeated rows add points
    with pytest.raises(ValueError, match="image_rows 20 is less than the depth maps' 24 rows"):
        fuse(**scene, pairs=None, preset="fusibile", image_rows=20)
    with pytest.raises(ValueError, match="image_rows must be a positive integer"):
        fuse(**scene, pairs=None, preset="fusibile", image_rows=0)


def test_cpu_results_are_deterministic(scene: dict) -> None:
    first = run_preset(scene)
    second = run_preset({k: torch.from_numpy(v) for k, v in scene.items()})
    np.testing.assert_array_equal(first[0], second[0])
    np.testing.assert_array_equal(first[1], second[1])


def test_bad_settings_are_reported(scene: dict) -> None:
    with pytest.raises(ValueError, match=r"\['reproj_px'\] do not apply to the fusibile method"):
        run_preset(scene, reproj_px=1.0)
    with pytest.raises(ValueError, match=r"disp_threshold must be > 0, got -0\.1"):
        run_preset(scene, disp_threshold=-0.1)
    with pytest.raises(ValueError, match=r"min_views must be an integer >= 0, got 2\.5"):
        run_preset(scene, min_views=2.5)
    with pytest.raises(ValueError, match=r"conf_threshold must be in \[0, 1\], got 80"):
        run_preset(scene, conf_threshold=80)
    with pytest.raises(ValueError, match="unknown fusion preset 'gipuma'"):
        fuse(**scene, pairs=None, preset="gipuma")
    with pytest.raises(ValueError, match=r"\['disp_threshold'\] do not apply to the geometric method"):
        fuse(**scene, pairs=None, preset="cvp", disp_threshold=0.1)
    with pytest.raises(ValueError, match="preset 'cvp' needs pairs"):
        fuse(**scene, pairs=None, preset="cvp")
    with pytest.raises(ValueError, match="pairs has 1 entries for 5 views"):
        fuse(**scene, pairs=[[1]], preset="fusibile")
    bad = {**scene, "depths": scene["depths"].copy()}
    bad["depths"][2, 3, 4] = np.nan
    with pytest.warns(
        UserWarning, match=r"view index\(es\) \[2\] contain NaN or inf; those views are left out"
    ):
        points, _ = run_preset(bad)
    assert 0 < len(points) < len(run_preset(scene)[0])  # the others still fuse, without view 2's points
    bad["depths"][:] = np.inf
    with pytest.raises(ValueError, match=r"no usable view: .* every view \[0, 1, 2, 3, 4\] contain NaN"):
        run_preset(bad)


def test_export_records_and_cli_accept_the_preset(
    tmp_path: Path, scene: dict, capsys: pytest.CaptureFixture[str]
) -> None:
    from mscvp_lit.callbacks import DepthMapExport
    from mscvp_lit.export import ScanViews, ViewRecord
    from mscvp_lit.export.__main__ import main as refuse
    from mscvp_lit.formats import CameraFile, write_cam_file, write_pair_file, write_pfm

    writer = DepthMapExport(output_dir=str(tmp_path), fusion="fusibile", fusion_overrides={"min_views": 2})
    assert writer.fusion.settings == FusibileSettings(conf_threshold=0.8, disp_threshold=0.13, min_views=2)
    with pytest.raises(ValueError, match="unknown fusion_overrides"):
        DepthMapExport(output_dir=str(tmp_path), fusion="fusibile", fusion_overrides={"reproj_px": 1.0})

    views = list(range(len(scene["depths"])))
    arrays = ("depths", "confidences", "images", "intrinsics", "extrinsics")
    records = [ViewRecord("scan1", v, *(scene[k][v] for k in arrays), 1.0, 10.0) for v in views]
    pairs = {v: [s for s in views if s != v] for v in views}
    points, _ = writer.fusion.fuse(ScanViews.from_records("scan1", records, pairs))
    np.testing.assert_array_equal(points, run_preset(scene, min_views=2)[0])

    run = tmp_path / "run"
    for v in views:
        write_pfm(run / "depth" / "scan1" / f"{v:08d}.pfm", scene["depths"][v])
        write_pfm(run / "confidence" / "scan1" / f"{v:08d}.pfm", scene["confidences"][v])
        camera = CameraFile(scene["extrinsics"][v], scene["intrinsics"][v], 1.0, 0.1)
        write_cam_file(run / "cams" / "scan1" / f"{v:08d}_cam.txt", camera)
    write_pair_file(run / "cams" / "scan1" / "pair.txt", {v: [(s, 0.0) for s in pairs[v]] for v in views})
    assert refuse(["--run-dir", str(run), "--preset", "fusibile", "--device", "cpu"]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (run / "points" / "scan1_fusibile.ply").is_file()
    # cameras are stored with 8 decimals: the cloud is the same up to rounding at the thresholds
    assert abs(report["num_points"] - len(run_preset(scene)[0])) <= 3
    assert refuse(["--run-dir", str(run), "--preset", "fusibile", "--reproj-px", "1"]) == 2
    assert "do not apply to the fusibile method" in capsys.readouterr().err


def test_export_config_selects_the_preset(tmp_path: Path) -> None:
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    config = OmegaConf.load(Path(__file__).resolve().parents[1] / "conf" / "callbacks" / "test_export.yaml")
    root = OmegaConf.create({"paths": {"output_dir": str(tmp_path)}, "data": {}, "seed": 0, "cb": config})
    writer = instantiate(root.cb.test_export, fusion="fusibile", fusion_overrides={"disp_threshold": 0.25})
    assert writer.fusion.preset == "fusibile"
    assert writer.fusion.settings == FusibileSettings(conf_threshold=0.8, disp_threshold=0.25, min_views=3)


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_cuda_matches_cpu(scene: dict) -> None:
    settings = fusion_preset("fusibile")
    cpu = fuse_fusibile(prepare_inputs(**scene), settings)
    on_cuda = {k: torch.from_numpy(v).cuda() for k, v in scene.items()}
    gpu = fuse_fusibile(prepare_inputs(**on_cuda), settings)
    assert gpu.kept.device.type == "cuda"
    np.testing.assert_array_equal(gpu.kept.cpu().numpy(), cpu.kept.numpy())
    np.testing.assert_allclose(gpu.points, cpu.points, rtol=0, atol=1e-5)
    assert np.abs(gpu.colors.astype(int) - cpu.colors).max() <= 1
