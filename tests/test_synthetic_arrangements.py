"""Scene arrangements of the built-in scenes: ``tabletop`` (the default, depth readable from the pixel
position) and ``scattered`` (only parallax tells the depth)."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from helpers import compose_app
from mscvp_lit.config.compose import instantiate_node
from mscvp_lit.data.datasets.synthetic import SyntheticDataModule, synthetic_folder_name
from mscvp_lit.data.synthetic import SyntheticParams, generate
from mscvp_lit.data.synthetic.__main__ import main as cli_main
from mscvp_lit.data.synthetic.generate import GENERATOR_VERSION
from mscvp_lit.data.synthetic.render import (
    DTU_DEPTH_INTERVAL,
    DTU_DEPTH_MIN,
    camera_arc,
    light_directions,
    render_view,
)
from mscvp_lit.data.synthetic.scene import make_scene
from mscvp_lit.data.synthetic.texture import surface_albedo
from mscvp_lit.formats import read_pfm

SCENES = 8


def depth_stack(arrangement: str, view: int) -> np.ndarray:
    """[SCENES, 32, 40] depth of camera ``view`` of the arc in scenes 0..SCENES-1."""
    cameras, lights = camera_arc(10, 32, 40), light_directions(1)
    return np.stack(
        [render_view(make_scene(arrangement, s), cameras[view], lights).depth for s in range(SCENES)]
    )


@pytest.mark.parametrize("view", [0, 7])
def test_only_scattered_scenes_hide_the_depth_from_the_pixel_position(view: int) -> None:
    # the spread of one pixel's depth over the scenes: what a network that does not match cannot know
    tabletop = np.median(depth_stack("tabletop", view).std(axis=0))
    scattered = np.median(depth_stack("scattered", view).std(axis=0))
    assert tabletop < 1.0  # most pixels see the same ground or backdrop point in every tabletop scene
    assert scattered > 50.0


def test_scattered_scenes_stay_inside_the_dtu_depth_range() -> None:
    low, high = DTU_DEPTH_MIN, DTU_DEPTH_MIN + 256 * DTU_DEPTH_INTERVAL
    for view in range(10):
        depth = depth_stack("scattered", view)
        assert depth.min() > low and depth.max() < high, view


def test_texture_scale_stretches_every_pattern_length() -> None:
    points = np.random.default_rng(0).uniform(-100.0, 100.0, size=(500, 3))
    np.testing.assert_array_equal(surface_albedo(2.0 * points, 11, scale=2.0), surface_albedo(points, 11))
    assert not np.allclose(surface_albedo(points, 11, scale=2.0), surface_albedo(points, 11))


def test_scattered_scenes_vary_their_texture_scales() -> None:
    scales = np.concatenate([make_scene("scattered", s).texture_scales for s in range(4)])
    assert scales.min() >= 0.5 and scales.max() <= 2.0 and scales.std() > 0.2
    assert make_scene("tabletop", 0).texture_scales == []  # every tabletop surface at scale 1


def test_the_default_arrangement_keeps_earlier_records_and_folders() -> None:
    params = SyntheticParams(num_scenes=2, num_views=3, num_lights=4, height=24, width=32)
    earlier = {key: value for key, value in asdict(params).items() if key != "arrangement"}
    expected = hashlib.sha1(json.dumps({"version": GENERATOR_VERSION, **earlier}, sort_keys=True).encode())
    assert params.digest() == expected.hexdigest()[:12]
    scattered = SyntheticParams(**{**asdict(params), "arrangement": "scattered"})
    assert scattered.record()["arrangement"] == "scattered" and scattered.digest() != params.digest()
    args = (5, 1, 2, 10, 7, 48, 64, 0, "dtu")
    assert synthetic_folder_name(*args) == synthetic_folder_name(*args, "tabletop")
    assert synthetic_folder_name(*args, "scattered") == synthetic_folder_name(*args) + "_scattered"


def test_an_unknown_arrangement_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match=r"'floating'.*tabletop, scattered"):
        SyntheticParams(arrangement="floating")
    with pytest.raises(ValueError, match="'floating'"):
        make_scene("floating", 0)


def test_cli_writes_scattered_scenes(tmp_path: Path) -> None:
    args = ["--scenes", "1", "--views", "3", "--lights", "4", "--height", "24", "--width", "32"]
    assert cli_main(["--out", str(tmp_path / "a"), *args, "--arrangement", "scattered"]) == 0
    assert cli_main(["--out", str(tmp_path / "b"), *args]) == 0
    record = json.loads((tmp_path / "a" / "params.json").read_text())
    assert record["arrangement"] == "scattered"
    rel = "dtu_train/Depths/scan1_train/depth_map_0000.pfm"
    assert not np.array_equal(read_pfm(tmp_path / "a" / rel), read_pfm(tmp_path / "b" / rel))


def test_the_data_module_reads_its_arrangement(tmp_path: Path) -> None:
    common = dict(root=tmp_path, num_train_scenes=1, num_val_scenes=1, num_test_scenes=1, num_views=3)
    common.update(num_lights=4, image_size=(24, 32), batch_size=1)
    module = SyntheticDataModule(**common, arrangement="scattered")
    assert module.data_dir.name.endswith("_scattered") and module.params.arrangement == "scattered"
    module.prepare_data()
    tabletop = generate(tmp_path / "tabletop", SyntheticParams(3, 3, 4, 24, 32))
    rel = "dtu_train/Depths/scan1_train/depth_map_0000.pfm"
    assert not np.array_equal(read_pfm(module.data_dir / rel), read_pfm(tabletop / rel))


@pytest.mark.parametrize("arrangement", ["tabletop", "scattered"])
def test_the_config_points_the_ground_truth_at_the_arrangements_folder(
    arrangement: str, tmp_path: Path
) -> None:
    cfg = compose_app([f"data.arrangement={arrangement}", f"paths.cache_dir={tmp_path}"], tmp_path)
    module = instantiate_node(cfg, "data")
    assert Path(str(cfg.data.dtu_gt_root)) == module.data_dir / "dtu_gt"
    assert module.params.arrangement == arrangement


def test_the_pretraining_recipe_is_the_measured_command(tmp_path: Path) -> None:
    # experiments/README.md, "Pretraining that matches": the run its numbers come from
    measured = [
        "model/loss=scale_free",
        "data.arrangement=scattered",
        "data.num_train_scenes=15",
        "test=false",
    ]
    recipe = compose_app(["experiment=pretrain_matching"], tmp_path)
    command = compose_app(measured, tmp_path)
    for key in ("data", "model", "trainer", "callbacks"):
        assert OmegaConf.to_container(recipe[key]) == OmegaConf.to_container(command[key]), key
    for key in ("train", "test", "seed", "epipolar_pixel_interval"):
        assert recipe[key] == command[key], key
