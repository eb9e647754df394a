"""Generic MVS dataset, layouts and DataModules: batch contract, K-consistent resize/crop, splits,
Hydra configs, and the small real data sets in /work/shared (skipped when absent)."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.utils import instantiate
from omegaconf import OmegaConf

from mscvp_lit.data import (
    BadSampleWarning,
    BlendedMVSDataModule,
    DTUDataModule,
    DTUTrainLayout,
    MVSDataset,
    MVSNetFolderDataModule,
    SyntheticDataModule,
    ViewTransform,
)
from mscvp_lit.data.datasets import synthetic as synthetic_dataset
from mscvp_lit.data.datasets.dtu import DTU_TEST_SCANS, DTU_TRAIN_SCANS, DTU_VAL_SCANS
from mscvp_lit.formats import read_cam_file, read_image, read_pair_file
from pose_check import depth_agreement

CONF = Path(__file__).resolve().parents[1] / "conf" / "data"
SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
SMALL = dict(
    image_size=[64, 80], num_views=10, num_lights=4, num_train_scenes=2, num_val_scenes=1, num_test_scenes=1
)
BATCH_KEYS = {
    "images",
    "intrinsics",
    "extrinsics",
    "depth_min",
    "depth_max",
    "depth",
    "mask",
    "scan",
    "view_ids",
}


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("cache")


def _synthetic(cache: Path, **kwargs) -> SyntheticDataModule:
    return SyntheticDataModule(root=cache, **{**SMALL, **kwargs})


def _check_batch(
    batch: dict, batch_size: int, views: int, height: int, width: int, with_depth: bool = True
) -> None:
    assert set(batch) == (BATCH_KEYS if with_depth else BATCH_KEYS - {"depth", "mask"})
    assert batch["images"].shape == (batch_size, views, 3, height, width)
    assert batch["images"].dtype == torch.float32
    assert float(batch["images"].min()) >= 0.0 and float(batch["images"].max()) <= 1.0
    assert (
        batch["intrinsics"].shape == (batch_size, views, 3, 3) and batch["intrinsics"].dtype == torch.float32
    )
    assert (
        batch["extrinsics"].shape == (batch_size, views, 4, 4) and batch["extrinsics"].dtype == torch.float32
    )
    assert batch["depth_min"].shape == (batch_size,) and batch["depth_min"].dtype == torch.float64
    assert batch["depth_max"].dtype == torch.float64 and bool((batch["depth_max"] > batch["depth_min"]).all())
    assert isinstance(batch["scan"], list) and len(batch["scan"]) == batch_size
    assert batch["view_ids"].shape == (batch_size, views) and batch["view_ids"].dtype == torch.int64
    if with_depth:
        assert batch["depth"].shape == (batch_size, height, width) and batch["depth"].dtype == torch.float32
        assert batch["mask"].dtype == torch.bool
        assert torch.equal(batch["mask"], batch["depth"] > 0)


def test_synthetic_batches_follow_the_contract(cache: Path) -> None:
    dm = _synthetic(cache, batch_size=2)
    dm.prepare_data()
    dm.setup("fit")
    dm.setup("test")
    assert len(dm.train_dataset) == 2 * 10 * 4 and len(dm.val_dataset) == 10 and len(dm.test_dataset) == 10
    batch = next(iter(dm.train_dataloader()))
    _check_batch(batch, 2, 3, 64, 80)
    assert torch.allclose(batch["depth_min"], torch.full((2,), 425.0, dtype=torch.float64))
    assert torch.allclose(batch["depth_max"], torch.full((2,), 1065.0, dtype=torch.float64))
    test_batch = next(iter(dm.test_dataloader()))
    _check_batch(test_batch, 1, 5, 64, 80)
    assert dm.dtu_gt_root == dm.data_dir / "dtu_gt"
    assert (dm.dtu_gt_root / "Points" / "stl" / "stl004_total.ply").is_file()


def test_views_follow_pair_order_and_test_api(cache: Path) -> None:
    dm = _synthetic(cache)
    dm.setup("test")
    test = dm.test_dataset
    assert test.scans == ["scan4"]
    pair = read_pair_file(dm.data_dir / "dtu_test" / "Cameras" / "pair.txt")
    assert test.pairs("scan4") == {ref: [s for s, _ in srcs] for ref, srcs in pair.items()}
    assert test.reference_views("scan4") == list(pair)
    for index in (0, 7):
        item = test[index]
        ref = int(item["view_ids"][0])
        assert item["view_ids"].tolist() == [ref, *test.pairs("scan4")[ref][:4]]
        cam = read_cam_file(dm.data_dir / "dtu_test" / "Cameras" / f"{ref:08d}_cam.txt")
        np.testing.assert_allclose(item["extrinsics"][0].numpy(), cam.extrinsic, rtol=1e-6, atol=1e-4)
        k, _ext = test.camera("scan4", ref)
        np.testing.assert_allclose(k, cam.intrinsic)
    with pytest.raises(KeyError, match="unknown scan"):
        test.pairs("scan99")


def test_loader_with_two_persistent_workers(cache: Path) -> None:
    dm = _synthetic(cache, batch_size=4, num_workers=2, persistent_workers=True, train_resize=[128, 160])
    dm.setup("fit")
    loader = dm.train_dataloader()
    assert loader.persistent_workers and loader.num_workers == 2
    for _epoch in range(2):
        seen = 0
        for step, batch in enumerate(loader):
            _check_batch(batch, batch["images"].shape[0], 3, 128, 160)
            seen += batch["images"].shape[0]
            if step == 3:
                break
        assert seen == 16


def test_nearest_x2_upsampling_scales_k(cache: Path) -> None:
    base = _synthetic(cache)
    up = _synthetic(cache, train_resize=[128, 160], image_interpolation="nearest")
    base.setup("fit")
    up.setup("fit")
    a, b = base.train_dataset[5], up.train_dataset[5]
    assert torch.equal(b["images"][:, :, ::2, ::2], a["images"])
    assert torch.equal(b["images"][:, :, 1::2, 1::2], a["images"])
    assert torch.equal(b["depth"][::2, ::2], a["depth"])
    expected = a["intrinsics"].clone()
    expected[:, :2] *= 2.0
    assert torch.allclose(b["intrinsics"], expected)
    assert torch.equal(a["extrinsics"], b["extrinsics"])


def test_crops_shift_the_principal_point(cache: Path) -> None:
    base = _synthetic(cache)
    base.setup("test")
    full = base.test_dataset[3]
    for mode, (y0, x0) in (("top_left", (0, 0)), ("center", (8, 12))):
        dm = _synthetic(cache, test_crop=[48, 56], crop_mode=mode)
        dm.setup("test")
        item = dm.test_dataset[3]
        assert torch.equal(item["images"], full["images"][:, :, y0 : y0 + 48, x0 : x0 + 56])
        assert torch.equal(item["depth"], full["depth"][y0 : y0 + 48, x0 : x0 + 56])
        shifted = full["intrinsics"].clone()
        shifted[:, 0, 2] -= x0
        shifted[:, 1, 2] -= y0
        assert torch.allclose(item["intrinsics"], shifted)


def test_view_transform_rejects_a_crop_larger_than_the_image() -> None:
    transform = ViewTransform.create(resize=[100, 120], crop=[128, 100])
    with pytest.raises(ValueError, match="larger than the image"):
        transform.output_size(50, 60)
    with pytest.raises(ValueError, match="crop_mode"):
        ViewTransform.create(crop_mode="middle")
    with pytest.raises(ValueError, match="resize must be"):
        ViewTransform.create(resize=[64])


def _agreement(item: dict, src_item: dict) -> float:
    k, e = item["intrinsics"].double().numpy(), item["extrinsics"].double().numpy()
    ks, es = src_item["intrinsics"].double().numpy(), src_item["extrinsics"].double().numpy()
    frac, count = depth_agreement(item["depth"].numpy(), k[0], e[0], src_item["depth"].numpy(), ks[0], es[0])
    assert count > 1000
    return frac


def _item_with_reference(dataset: MVSDataset, scan: str, view: int, light: int | None = None) -> dict:
    index = next(
        i
        for i, s in enumerate(dataset.samples)
        if s.scan == scan and s.view_ids[0] == view and light in (None, s.light)
    )
    return dataset[index]


@pytest.mark.parametrize("resize", [None, [128, 160]])
def test_synthetic_reference_depth_agrees_with_source_depth(cache: Path, resize: list[int] | None) -> None:
    dm = _synthetic(cache, train_resize=resize)
    dm.setup("fit")
    for index in (0, 13, 30):
        item = dm.train_dataset[index]
        src = int(item["view_ids"][1])
        src_item = _item_with_reference(dm.train_dataset, item["scan"], src)
        assert _agreement(item, src_item) > 0.9


def test_synthetic_blendedmvs_layout(cache: Path) -> None:
    dm = _synthetic(cache, layout="blendedmvs")
    dm.setup("fit")
    dm.setup("test")
    item = dm.train_dataset[0]
    ref = int(item["view_ids"][0])
    image = read_image(dm.data_dir / "blendedmvs" / item["scan"] / "blended_images" / f"{ref:08d}.jpg")
    assert torch.equal(item["images"][0], torch.from_numpy(image).permute(2, 0, 1))  # not the _masked image
    assert float(item["depth_max"]) < 1065.0  # the 4-number depth line's own maximum
    _check_batch(next(iter(dm.test_dataloader())), 1, 5, 64, 80)


def test_mvsnet_folder_layout(cache: Path, tmp_path: Path) -> None:
    dm = _synthetic(cache)
    dm.setup("test")
    source = dm.data_dir / "dtu_test"
    scene = tmp_path / "myscene"
    (scene / "images").mkdir(parents=True)
    (scene / "depths").mkdir()
    shutil.copytree(source / "Cameras", scene / "cams")
    shutil.move(scene / "cams" / "pair.txt", scene / "pair.txt")
    for view in range(10):
        shutil.copy(
            source / "Rectified" / "scan4" / f"rect_{view + 1:03d}_3_r5000.png",
            scene / "images" / f"{view:08d}.png",
        )
        shutil.copy(
            source / "Depths" / "scan4" / f"depth_map_{view:04d}.pfm", scene / "depths" / f"{view:08d}.pfm"
        )
    for root in (scene, tmp_path):  # one scene folder, or a folder of scenes
        folder = MVSNetFolderDataModule(root=root)
        folder.setup("test")
        assert folder.test_dataset.scans == ["myscene"]
        a, b = folder.test_dataset[2], dm.test_dataset[2]
        for key in ("images", "intrinsics", "extrinsics", "depth", "view_ids"):
            assert torch.equal(a[key], b[key]), key


def test_dtu_standard_split() -> None:
    # the MVSNet split: 79 / 18 / 22 distinct scans, no scan in two splits, all among DTU's 128
    splits = [DTU_TRAIN_SCANS, DTU_VAL_SCANS, DTU_TEST_SCANS]
    assert [len(set(scans)) for scans in splits] == [79, 18, 22] == [len(scans) for scans in splits]
    every = set().union(*splits)
    assert len(every) == 79 + 18 + 22 and every <= set(range(1, 129))
    # the evaluation scans every DTU table reports on include scans 1, 24 and 118 (not used to train)
    assert {1, 24, 118} <= set(DTU_TEST_SCANS)
    cfg = OmegaConf.load(CONF / "dtu.yaml")
    # the config defers to the one list in data/datasets/dtu.py
    assert cfg.train_scans is None and cfg.val_scans is None and cfg.test_scans is None
    dm = DTUDataModule()
    assert dm.scans["train"] == [f"scan{n}" for n in DTU_TRAIN_SCANS]
    assert dm.scans["val"] == [f"scan{n}" for n in DTU_VAL_SCANS]
    assert dm.scans["test"] == [f"scan{n}" for n in DTU_TEST_SCANS]
    assert dm.scans["test"][9] == "scan24"
    with pytest.raises(ValueError, match=r"data\.root is not set"):
        dm.setup("test")


REQUIRED_KEYS = {
    "_target_", "root", "dtu_gt_root", "batch_size", "num_workers", "pin_memory", "persistent_workers",
    "train_views", "test_views", "train_resize", "train_crop", "test_resize", "test_crop", "on_bad_sample",
}  # fmt: skip


@pytest.mark.parametrize("name", ["synthetic", "dtu", "blendedmvs", "mvsnet_folder"])
def test_configs_instantiate(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF.parent), version_base="1.3"):
        data = compose(f"data/{name}").data  # with the shared keys of data/common/loader.yaml
    GlobalHydra.instance().clear()
    assert set(data.keys()) >= REQUIRED_KEYS
    assert data.train_views == 3 and data.test_views == 5 and data.on_bad_sample == "error"
    cfg = OmegaConf.create({"paths": {"cache_dir": str(tmp_path)}, "data": data})
    dm = instantiate(cfg.data)
    assert dm.num_views == {"train": 3, "val": 3, "test": 5}
    assert dm.batch_sizes["train"] == data.batch_size
    if name == "synthetic":
        assert dm.root == tmp_path / "synthetic"
        assert dm.dtu_gt_root == dm.data_dir / "dtu_gt"  # the config's interpolation names the same folder
        for key, value in (
            ("scene_seed", 5),
            ("image_size", [64, 80]),
            ("num_val_scenes", 2),
            ("layout", "blendedmvs"),
        ):
            changed = OmegaConf.merge(cfg, {"data": {key: value}})
            other = instantiate(changed.data)
            assert other.dtu_gt_root == other.data_dir / "dtu_gt" != dm.dtu_gt_root
        # a new generator version moves the data and the config's ground-truth path together
        monkeypatch.setattr(synthetic_dataset, "GENERATOR_VERSION", 99)
        bumped = instantiate(cfg.data)
        assert bumped.data_dir.name.startswith("g99_")
        assert bumped.dtu_gt_root == bumped.data_dir / "dtu_gt"
    if name == "dtu":
        assert dm.transforms["train"].resize == (256, 320) and dm.transforms["test"].crop == (1184, 1600)


# ------------------------------------------------------------------------------------- real data

HOLOLENS = SHARED / "hololens_mini"
DTU24 = SHARED / "dtu_scan24_mini"


@pytest.mark.skipif(not HOLOLENS.is_dir(), reason="/work/shared/data/hololens_mini is absent")
def test_hololens_through_the_blendedmvs_datamodule() -> None:
    dm = BlendedMVSDataModule(root=HOLOLENS, on_bad_sample="skip", validate="quick")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        dm.setup("fit")
        dm.setup("test")
    assert len(dm.train_dataset) == 75
    # view 74 has only 3 sources: the 5-view test set skips it, with a warning naming pair.txt
    assert len(dm.test_dataset) == 74 and 74 not in dm.test_dataset.reference_views("hololens000")
    messages = [str(w.message) for w in caught if issubclass(w.category, BadSampleWarning)]
    assert any("pair.txt:151" in m and "view 74 has 3 source views" in m for m in messages)
    item = dm.train_dataset[0]
    _check_batch(
        {k: (v.unsqueeze(0) if torch.is_tensor(v) else [v]) for k, v in item.items()}, 1, 3, 256, 384
    )
    cam = read_cam_file(HOLOLENS / "hololens000" / "cams" / "00000000_cam.txt")
    assert float(item["depth_min"]) == pytest.approx(cam.depth_min) and float(
        item["depth_max"]
    ) == pytest.approx(3890.7)
    fractions = []
    for ref in (0, 37, 74):
        item = _item_with_reference(dm.train_dataset, "hololens000", ref)
        src_item = _item_with_reference(dm.train_dataset, "hololens000", int(item["view_ids"][1]))
        fractions.append(_agreement(item, src_item))
    assert min(fractions) > 0.8, fractions


@pytest.mark.skipif(not DTU24.is_dir(), reason="/work/shared/data/dtu_scan24_mini is absent")
def test_dtu_scan24_through_the_dtu_datamodule() -> None:
    dm = DTUDataModule(root=DTU24, test_scans=[24], test_crop=[1184, 1600], validate="quick")
    dm.setup("test")
    test = dm.test_dataset
    assert test.scans == ["scan24"]
    assert test.reference_views("scan24") == [0, 1, 2, 8, 9, 10, 11, 12, 13, 14]  # ids from pair.txt
    assert test.pairs("scan24")[0] == [1, 10, 9, 12, 11, 2, 13, 8, 14]
    item = test[0]
    assert set(item) == BATCH_KEYS - {"depth", "mask"}
    assert item["images"].shape == (5, 3, 1184, 1600)
    assert item["view_ids"].tolist() == [0, 1, 10, 9, 12]
    cam = read_cam_file(DTU24 / "Cameras" / "00000000_cam.txt")
    np.testing.assert_allclose(
        item["intrinsics"][0].numpy(), cam.intrinsic, rtol=1e-6
    )  # top-left crop: K unchanged
    assert float(item["depth_min"]) == 425.0 and float(item["depth_max"]) == 1065.0
    full = read_image(DTU24 / "Rectified" / "scan24" / "rect_001_3_r5000.png")
    assert torch.equal(item["images"][0], torch.from_numpy(full[:1184]).permute(2, 0, 1))
    # the verification point of the data README: 650 mm in front of camera 0 projects into every view
    point = np.linalg.inv(cam.extrinsic) @ np.array([0.0, 0.0, 650.0, 1.0])
    for k, ext in zip(item["intrinsics"].double().numpy(), item["extrinsics"].double().numpy(), strict=True):
        uvw = k @ (ext @ point)[:3]
        assert 0 <= uvw[0] / uvw[2] < 1600 and 0 <= uvw[1] / uvw[2] < 1184 and 425 < uvw[2] < 1065


def test_dtu_train_layout_file_names(tmp_path: Path) -> None:
    layout = DTUTrainLayout(tmp_path, lights=(0, 6))
    assert layout.image_file("scan3", 0, 6) == tmp_path / "Rectified" / "scan3_train" / "rect_001_6_r5000.png"
    assert layout.depth_file("scan3", 48) == tmp_path / "Depths" / "scan3_train" / "depth_map_0048.pfm"
    assert layout.camera_file("scan3", 48) == tmp_path / "Cameras" / "00000048_cam.txt"
