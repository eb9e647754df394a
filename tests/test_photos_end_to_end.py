"""Own photos end to end, as the README says: the bridge with no flags on the 75 HoloLens frames, its
depth ranges against the sensor depth, the app on the written scene, photos of two sizes, too few photos,
and ``python -m mscvp_lit.reconstruct``. COLMAP runs are slow (``-m slow``) and need pycolmap."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from helpers import REPO, SHARED, SUBPROCESS_TIMEOUT_S, cli_env, read_metrics, run_cli
from mscvp_lit import reconstruct
from mscvp_lit.data import MVSNetFolderLayout
from mscvp_lit.data.dataset import MVSDataset
from mscvp_lit.evaluation.sensor import similarity_align
from mscvp_lit.formats import read_cam_file, read_image_size, read_pfm

SCAN = SHARED / "data" / "hololens_mini" / "hololens000"
FRAMES = 75


def bridge(images: Path, out: Path, *flags: str) -> subprocess.CompletedProcess[str]:
    """``python -m mscvp_lit.colmap --images IMAGES --out OUT`` (the README's first command)."""
    return subprocess.run(
        [sys.executable, "-m", "mscvp_lit.colmap", "--images", str(images), "--out", str(out), *flags],
        cwd=REPO, env=cli_env(), capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S, check=False,
    )  # fmt: skip


def need_frames() -> None:
    pytest.importorskip("pycolmap")
    if not SCAN.is_dir():
        pytest.skip(f"{SCAN} not present")


@pytest.fixture(scope="module")
def hololens_scene(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """The 75 frames copied to a folder of their own and turned into a scene with no flags."""
    need_frames()
    root = tmp_path_factory.mktemp("photos")
    shutil.copytree(SCAN / "blended_images", root / "photos")
    result = bridge(root / "photos", root / "scene")
    print(result.stderr)  # the stage times (pytest -s)
    assert result.returncode == 0, result.stderr[-3000:]
    return root / "scene", result.stderr + result.stdout


def sensor_alignment(scene: Path) -> tuple[list[str], float]:
    """The input names of the scene's views and the scale from the scene's unit to the sensor's (mm)."""
    names = (scene / "source_images.txt").read_text().splitlines()
    ours = [read_cam_file(scene / "cams" / f"{k:08d}_cam.txt").extrinsic for k in range(len(names))]
    sensor = [read_cam_file(SCAN / "cams" / f"{Path(n).stem}_cam.txt").extrinsic for n in names]
    centres = np.array([-e[:3, :3].T @ e[:3, 3] for e in ours])
    truth = np.array([-e[:3, :3].T @ e[:3, 3] for e in sensor])
    scale, _, _ = similarity_align(centres, truth)
    return names, scale


@pytest.mark.slow
def test_no_flags_one_camera_one_size_and_the_scene_loads(hololens_scene: tuple[Path, str]) -> None:
    scene, output = hololens_scene
    assert "1 camera for 75 photos (same size, no EXIF)" in output
    summary = json.loads(output.strip().splitlines()[-1])
    assert summary["images"] == FRAMES and summary["registered"] >= 0.9 * FRAMES
    sizes = {read_image_size(p) for p in (scene / "images").glob("*.jpg")}
    assert len(sizes) == 1 and summary["size"] == "{1}x{0}".format(*sizes.pop())
    dataset = MVSDataset(MVSNetFolderLayout(scene), [scene.name], 5, depth="none")
    assert len(dataset) == summary["views"]


@pytest.mark.slow
def test_depth_ranges_hold_the_sensor_depth(hololens_scene: tuple[Path, str]) -> None:
    scene, _ = hololens_scene
    names, scale = sensor_alignment(scene)
    inside = []
    for k, name in enumerate(names):
        camera = read_cam_file(scene / "cams" / f"{k:08d}_cam.txt")
        depth = read_pfm(SCAN / "rendered_depth_maps" / f"{Path(name).stem}.pfm")
        valid = depth[depth > 0] / scale  # sensor mm -> the scene's unit
        near, far = camera.depth_range()
        inside.append(float(np.mean((valid >= near) & (valid <= far))))
    worst = int(np.argmin(inside))
    print(f"sensor depth inside the written range: median {np.median(inside):.3f}, worst {min(inside):.3f}")
    assert min(inside) >= 0.95, f"view {worst} ({names[worst]}): {inside[worst]:.1%} inside"


@pytest.mark.slow
def test_the_app_runs_on_the_scene(hololens_scene: tuple[Path, str], tmp_path: Path) -> None:
    scene, _ = hololens_scene
    run_dir = tmp_path / "run"
    # the README's second command (no checkpoint is shipped to the tests: a freshly initialised network),
    # on a tiny budget: 3 reference views at a quarter of the pixels
    result = run_cli(
        "data=mvsnet_folder", f"data.root={scene}", "train=false", f"hydra.run.dir={run_dir}",
        "logger=csv", "++trainer.limit_test_batches=3", "data.test_resize=[128,192]", timeout=SUBPROCESS_TIMEOUT_S,
    )  # fmt: skip
    assert result.returncode == 0, (result.stdout + result.stderr)[-4000:]
    assert read_metrics(run_dir)["status"] == "ok"
    assert (run_dir / "points" / f"{scene.name}.ply").is_file()
    assert len(list((run_dir / "depth" / scene.name).glob("*.pfm"))) == 3


@pytest.mark.slow
def test_photos_of_two_sizes_get_two_cameras_and_one_written_size(tmp_path: Path) -> None:
    need_frames()
    photos = tmp_path / "photos"
    photos.mkdir()
    for k, source in enumerate(sorted((SCAN / "blended_images").glob("*.jpg"))):
        image = cv2.imread(str(source))
        if k % 4 == 1:  # every 4th frame from a "second camera" at 0.8 of the size
            image = cv2.resize(image, (307, 205), interpolation=cv2.INTER_AREA)
        cv2.imwrite(str(photos / source.name), image, [cv2.IMWRITE_JPEG_QUALITY, 95])
    result = bridge(photos, tmp_path / "scene")
    print(result.stderr)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "2 cameras for 75 photos (by image size, no EXIF): 56 at 384x256; 19 at 307x205" in result.stderr
    scene = tmp_path / "scene"
    names = (scene / "source_images.txt").read_text().splitlines()
    small = [k for k, n in enumerate(names) if int(Path(n).stem) % 4 == 1]
    assert len(small) >= 15  # the small frames register too
    sizes = {read_image_size(p) for p in (scene / "images").glob("*.jpg")}
    assert len(sizes) == 1
    # the small frames' cameras were scaled up to the common size: their focal length matches the others'
    focal = [read_cam_file(scene / "cams" / f"{k:08d}_cam.txt").intrinsic[0, 0] for k in range(len(names))]
    big = [f for k, f in enumerate(focal) if k not in small]
    assert abs(np.median([focal[k] for k in small]) / np.median(big) - 1) < 0.03
    MVSDataset(MVSNetFolderLayout(scene), [scene.name], 5, depth="none")


def test_three_photos_are_too_few_in_one_paragraph(tmp_path: Path) -> None:
    pytest.importorskip("pycolmap")
    if not SCAN.is_dir():
        pytest.skip(f"{SCAN} not present")
    photos = tmp_path / "photos"
    photos.mkdir()
    for k in range(3):
        shutil.copy(SCAN / "blended_images" / f"{k:08d}.jpg", photos)
    result = bridge(photos, tmp_path / "scene")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {photos}: 3 photos are too few")
    assert "at least 5 registered views" in lines[0] and "data.test_views=3" in lines[0]
    assert not (tmp_path / "scene").exists()


# ------------------------------------------------------------------------------------ reconstruct


def test_reconstruct_without_a_checkpoint_says_to_pass_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(reconstruct, "PACKAGED_CKPT", tmp_path / "weights" / "real_frames.ckpt")
    photos = tmp_path / "photos"
    photos.mkdir()
    assert reconstruct.main(["--images", str(photos), "--out", str(tmp_path / "out")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: no checkpoint")
    assert "--ckpt PATH" in lines[0] and "python -m mscvp_lit.compat convert" in lines[0]
    assert str(tmp_path / "weights" / "real_frames.ckpt") in lines[0]
    assert not (tmp_path / "out").exists()
    assert (
        reconstruct.main(["--images", str(photos), "--out", str(tmp_path / "o"), "--ckpt", "nope.ckpt"]) == 2
    )
    assert "--ckpt nope.ckpt: no such file" in capsys.readouterr().err


def test_photos_get_the_levels_whose_coarsest_is_the_trained_one(tmp_path: Path) -> None:
    """The packaged weights trained at 128 rows with 3 levels (coarsest 32 rows): photos of other sizes
    get the level count whose coarsest level is nearest 32 rows."""
    assert [reconstruct.evaluation_levels(rows) for rows in (100, 128, 240, 256, 576, 1184, 5000)] == [
        3, 3, 4, 4, 5, 6, 7,
    ]  # fmt: skip
    card = tmp_path / "card.json"
    card.write_text(json.dumps({"trained_size": [64, 96], "trained_levels": 2}))
    assert reconstruct.evaluation_levels(240, card) == 4  # coarsest 32 rows again
    card.write_text("{}")
    assert reconstruct.evaluation_levels(240, card) is None


def test_reconstruct_evaluates_its_checkpoint_without_the_datas_start_weights(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The app config reconstruct composes (no Hydra run, so every key counts as given) evaluates the
    checkpoint: the data's default init_from (a training's start) must not make it refuse ckpt_path."""
    from hydra import compose, initialize_config_dir

    from mscvp_lit.app import context
    from mscvp_lit.app.start import start_weights
    from mscvp_lit.config.compose import config_dir
    from mscvp_lit.errors import ConfigError

    # as in reconstruct's process: no Hydra run (another test may have left Hydra's runtime config set)
    monkeypatch.setattr(context, "hydra_config", lambda: None)

    overrides = reconstruct.app_overrides(
        tmp_path / "scene", tmp_path / "run", reconstruct.PACKAGED_CKPT, 2, 2
    )
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose("main", overrides=overrides)
        with_default = compose("main", overrides=[o for o in overrides if o != "init_from=null"])
    assert cfg.init_from is None and start_weights(cfg, model=None) is None
    assert with_default.init_from == "packaged:pretrain_matching"  # what the data alone would start from
    with pytest.raises(ConfigError, match="both set"):
        start_weights(with_default, model=None)


@pytest.mark.slow
def test_reconstruct_prints_the_paths_and_warns_on_an_empty_cloud(
    hololens_scene: tuple[Path, str], tmp_path: Path
) -> None:
    official = SHARED / "fixtures" / "official_eval" / "cvp_mvsnet_random_official_format.ckpt"
    if not official.is_file():
        pytest.skip(f"{official} not present")
    ckpt = tmp_path / "random.ckpt"  # random weights: the fused cloud is empty
    subprocess.run(
        [sys.executable, "-m", "mscvp_lit.compat", "convert", str(official), str(ckpt), "--variant", "cvp_mvsnet"],
        cwd=REPO, env=cli_env(), check=True, capture_output=True, text=True,
    )  # fmt: skip
    scene, _ = hololens_scene
    out = tmp_path / "out"
    command = [
        sys.executable, "-m", "mscvp_lit.reconstruct", "--images", str(SCAN / "blended_images"),
        "--out", str(out), "--ckpt", str(ckpt), f"--colmap=--sparse {scene / 'sparse'}",
        "--", "model/net=cvp_official", "++trainer.limit_test_batches=3", "data.test_resize=[128,192]",
        # 3 depth maps, and cvp asks for 3 agreeing sources: no pixel can pass, whatever the weights
        "callbacks.test_export.fusion=cvp",
    ]  # fmt: skip
    result = subprocess.run(
        command,
        cwd=REPO,
        env=cli_env(),
        capture_output=True,
        text=True,
        timeout=SUBPROCESS_TIMEOUT_S,
        check=False,
    )
    assert result.returncode == 0, result.stderr[-4000:]
    stages = [line for line in result.stderr.splitlines() if line.startswith("[")]
    assert [s.split("]")[0] for s in stages] == ["[1/4", "[2/4", "[3/4", "[4/4"]
    assert stages[-1].startswith("[4/4] depth maps and fusion: 3 depth maps")
    lines = result.stdout.strip().splitlines()
    assert lines[0].startswith(f"scene:      {out / 'scene'}")
    assert lines[1] == f"depth maps: {out / 'run' / 'depth' / 'scene'}/*.pfm"
    assert lines[2] == (
        f"points:     {out / 'run' / 'points' / 'scene.ply'}  (0 points, 0 per view, 0.00 % of the views' pixels)"
    )
    assert "warning: the fused cloud is empty" in result.stderr
    assert len(list((out / "run" / "depth" / "scene").glob("*.pfm"))) == 3
    assert json.loads((out / "reconstruct.json").read_text())["fused_points"] == 0


# the frames the packaged weights never saw (their card: trained on views 0-55, held out 60-74, 56-59 the gap)
UNSEEN_FRAMES = range(56, FRAMES)


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="issue target not met yet: on 2026-12-25, with the principal point refined and SIFT's threshold at "
    "0.002, the cloud meets its targets (22459 points per view, median 44 mm, 56 % within 50 mm) but the unseen "
    "views' depth MAE is 422 mm (target 300; the last three frames 587-904 mm) (experiments/README.md, "
    "'COLMAP's calibration')",
)
def test_reconstruct_with_no_flags_holds_against_the_sensor(tmp_path: Path) -> None:
    """``python -m mscvp_lit.reconstruct`` with no flags on the 75 frames, checked against the sensor
    (``mscvp_lit.evaluation.sensor``): the depth maps of the views the packaged weights never saw, at the
    photo size, and the fused cloud. Targets: depth MAE <= 300 mm; >= 2500 points per view (200k from
    ~80 photos); median distance to the sensor surface <= 50 mm with at least half of the points within 50 mm.
    (A short segment alone, e.g. only the unseen frames, maps to a twisted COLMAP model: README.)"""
    from mscvp_lit.evaluation.sensor import check_reconstruction

    need_frames()
    photos = tmp_path / "photos"
    shutil.copytree(SCAN / "blended_images", photos)
    out = tmp_path / "out"
    result = subprocess.run(
        [sys.executable, "-m", "mscvp_lit.reconstruct", "--images", str(photos), "--out", str(out)],
        cwd=REPO, env=cli_env(), capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S, check=False,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-4000:]
    check = check_reconstruction(out, SCAN)
    (cloud,) = check.clouds
    unseen = [v["mae"] for v in check.per_view if int(Path(str(v["photo"])).stem) in UNSEEN_FRAMES]
    print(json.dumps(check.to_dict()["clouds"]), unseen)  # pytest -s
    assert check.views >= 0.9 * FRAMES  # COLMAP registers (nearly) every frame
    assert len(unseen) >= 0.8 * len(UNSEEN_FRAMES) and None not in unseen
    assert cloud.points_per_view >= 2500
    assert float(np.mean(unseen)) <= 300.0  # type: ignore[arg-type]
    assert cloud.median_distance is not None and cloud.median_distance <= 50.0
    assert cloud.share_near is not None and cloud.share_near >= 0.5
