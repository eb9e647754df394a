"""Broken datasets (built from the synthetic writer): every problem raises a clear error naming the
file, or with on_bad_sample="skip" warns and drops exactly the samples that need the broken file."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from mscvp_lit.data import (
    BadSampleWarning,
    DataFormatError,
    DTUDataModule,
    DTUTestLayout,
    DTUTrainLayout,
    MVSDataset,
)
from mscvp_lit.data.synthetic import SyntheticParams, generate
from mscvp_lit.formats import read_pair_file, read_pfm, write_pair_file, write_pfm

PARAMS = SyntheticParams(num_scenes=1, num_views=5, num_lights=4, height=32, width=40, seed=11)
LIGHTS = (0, 3)


@pytest.fixture(scope="module")
def pristine(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return generate(tmp_path_factory.mktemp("bad") / "scenes", PARAMS)


@pytest.fixture
def root(pristine: Path, tmp_path: Path) -> Path:
    """A private copy of the DTU training layout to break."""
    return Path(shutil.copytree(pristine / "dtu_train", tmp_path / "dtu_train"))


def build(root: Path, mode: str = "error", validate: str = "full", num_views: int = 3) -> MVSDataset:
    return MVSDataset(
        DTUTrainLayout(root, LIGHTS),
        ["scan1"],
        num_views,
        on_bad_sample=mode,
        validate=validate,
        name="train",
        config_prefix="data.train_",
    )


def image(root: Path, view: int, light: int = 3) -> Path:
    return root / "Rectified" / "scan1_train" / f"rect_{view + 1:03d}_{light}_r5000.png"


def depth(root: Path, view: int) -> Path:
    return root / "Depths" / "scan1_train" / f"depth_map_{view:04d}.pfm"


def camera(root: Path, view: int) -> Path:
    return root / "Cameras" / f"{view:08d}_cam.txt"


def assert_skips(root: Path, pattern: str, uses_broken, validate: str = "full") -> MVSDataset:
    """Skip mode: a BadSampleWarning matching ``pattern``; the samples for which ``uses_broken(sample)``
    are gone, every other sample is kept and loads."""
    with pytest.warns(BadSampleWarning, match=pattern):
        dataset = build(root, "skip", validate)
    assert dataset.samples and not any(uses_broken(s) for s in dataset.samples)
    assert len(dataset) == 5 * len(LIGHTS) - sum(dataset_problem[1] for dataset_problem in dataset.problems)
    for index in range(len(dataset)):
        item = dataset[index]
        assert bool(item["mask"].any())
    return dataset


def test_pristine_copy_is_fine(root: Path) -> None:
    assert len(build(root)) == 5 * len(LIGHTS)


def test_missing_image(root: Path) -> None:
    image(root, 1).unlink()
    with pytest.raises(DataFormatError, match=r"rect_002_3_r5000\.png: image file does not exist"):
        build(root)
    assert_skips(
        root, r"rect_002_3_r5000\.png: image file does not exist", lambda s: 1 in s.view_ids and s.light == 3
    )


@pytest.mark.parametrize("validate", ["quick", "full"])
def test_corrupt_image(root: Path, validate: str) -> None:
    image(root, 2, 0).write_bytes(b"garbage, not a png")
    problem = "not a PNG or JPEG" if validate == "quick" else "cannot decode"
    with pytest.raises(DataFormatError, match=rf"rect_003_0_r5000\.png: {problem}"):
        build(root, validate=validate)
    assert_skips(root, "rect_003_0_r5000", lambda s: 2 in s.view_ids and s.light == 0, validate)


def test_truncated_image_is_caught_at_setup_or_at_load(root: Path) -> None:
    path = image(root, 0, 0)
    path.write_bytes(path.read_bytes()[:200])  # header intact, pixel data cut
    with pytest.raises(DataFormatError, match=r"rect_001_0_r5000\.png: cannot decode"):
        build(root, validate="full")
    dataset = build(root, validate="quick")  # headers only: passes setup ...
    index = next(i for i, s in enumerate(dataset.samples) if s.view_ids[0] == 0 and s.light == 0)
    with pytest.raises(DataFormatError, match=r"rect_001_0_r5000\.png: cannot decode"):
        dataset[index]  # ... but never yields a wrong batch


@pytest.mark.parametrize("validate", ["quick", "full"])
def test_truncated_pfm(root: Path, validate: str) -> None:
    path = depth(root, 3)
    path.write_bytes(path.read_bytes()[:-100])
    with pytest.raises(DataFormatError, match=r"depth_map_0003\.pfm: truncated PFM"):
        build(root, validate=validate)
    assert_skips(root, "truncated PFM", lambda s: s.view_ids[0] == 3, validate)


def test_camera_with_wrong_number_of_values(root: Path) -> None:
    path = camera(root, 2)
    path.write_text(path.read_text().replace("425.000000 2.500000", "425.000000 2.500000 7"))
    with pytest.raises(DataFormatError, match=r"00000002_cam\.txt:12: depth line: expected 2 .* found 3"):
        build(root)
    assert_skips(root, "00000002_cam.txt:12", lambda s: 2 in s.view_ids)


def test_non_invertible_extrinsic(root: Path) -> None:
    path = camera(root, 4)
    lines = path.read_text().splitlines()
    lines[2] = lines[1]  # two equal rotation rows
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataFormatError, match=r"00000004_cam\.txt: extrinsic is not invertible"):
        build(root)
    assert_skips(root, "not invertible", lambda s: 4 in s.view_ids)


def test_pair_file_naming_a_missing_view(root: Path) -> None:
    pair = root / "Cameras" / "pair.txt"
    lines = pair.read_text().splitlines()
    fields = lines[2].split()  # sources of view 0 (line 3)
    fields[1] = "42"
    lines[2] = " ".join(fields)
    pair.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        DataFormatError, match=r"pair\.txt:3: scan scan1: view 42 is named here but its camera file"
    ):
        build(root)
    assert_skips(root, "view 42", lambda s: s.view_ids[0] == 0)


@pytest.mark.parametrize("validate", ["quick", "full"])
def test_depth_map_size_differs_from_image(root: Path, validate: str) -> None:
    write_pfm(depth(root, 1), np.full((16, 20), 600.0, np.float32))
    with pytest.raises(
        DataFormatError, match=r"depth_map_0001\.pfm: depth map is 20x16 but its image .* is 40x32"
    ):
        build(root, validate=validate)
    assert_skips(root, "depth map is 20x16", lambda s: s.view_ids[0] == 1, validate)


@pytest.mark.parametrize("bad_value", [np.nan, np.inf])
def test_nan_or_inf_depth(root: Path, bad_value: float) -> None:
    values = read_pfm(depth(root, 2))
    values[5, 7] = bad_value
    write_pfm(depth(root, 2), values)
    with pytest.raises(DataFormatError, match=r"depth_map_0002\.pfm: depth map holds 1 NaN/inf values"):
        build(root, validate="full")
    assert_skips(root, "NaN/inf", lambda s: s.view_ids[0] == 2)
    quick = build(root, validate="quick")  # header checks pass; loading refuses the map
    index = next(i for i, s in enumerate(quick.samples) if s.view_ids[0] == 2)
    with pytest.raises(DataFormatError, match="NaN/inf"):
        quick[index]


def test_negative_depth(root: Path) -> None:
    values = read_pfm(depth(root, 0))
    values[0, 0] = -3.0
    write_pfm(depth(root, 0), values)
    with pytest.raises(DataFormatError, match=r"depth_map_0000\.pfm: depth map holds 1 negative"):
        build(root)


def test_empty_scan_list(root: Path) -> None:
    with pytest.raises(ValueError, match="scan list is empty"):
        MVSDataset(DTUTrainLayout(root), [], 3)
    dm = DTUDataModule(root=root, train_scans=[], val_scans=[1], test_scans=[1])
    with pytest.raises(ValueError, match=r"DTUDataModule\.train: the scan list is empty"):
        dm.setup("fit")


def test_missing_scan_folder(root: Path) -> None:
    with pytest.raises(DataFormatError, match=r"scan77_train: scan 'scan77': folder does not exist"):
        MVSDataset(DTUTrainLayout(root), ["scan1", "scan77"], 3)
    with pytest.warns(BadSampleWarning, match="scan77"):
        dataset = MVSDataset(DTUTrainLayout(root, LIGHTS), ["scan1", "scan77"], 3, on_bad_sample="skip")
    assert dataset.scans == ["scan1"] and len(dataset) == 10


def test_intrinsics_for_another_image_size(root: Path) -> None:
    path = camera(root, 1)
    lines = path.read_text().splitlines()
    k_row = lines[7].split()
    lines[7] = " ".join([k_row[0], k_row[1], str(float(k_row[2]) * 10)])
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        DataFormatError, match=r"00000001_cam\.txt: principal point .* outside the 40x32 image"
    ):
        build(root)


def test_too_few_source_views(root: Path) -> None:
    with pytest.raises(
        DataFormatError, match=r"pair\.txt:3: scan scan1: view 0 has 4 source views, 5 needed"
    ):
        build(root, num_views=6)
    with pytest.raises(ValueError, match="no valid samples"), pytest.warns(BadSampleWarning):
        build(root, "skip", num_views=6)


def test_too_few_sources_suggests_a_view_count_that_fits_every_view(root: Path) -> None:
    """View 0 is the first short one, view 2 the shortest: the hint must fit view 2 as well."""
    pair_path = root / "Cameras" / "pair.txt"
    pairs = read_pair_file(pair_path)
    pairs[2] = pairs[2][:1]
    write_pair_file(pair_path, pairs)
    with pytest.raises(DataFormatError, match="view 0 has 4 source views") as info:
        build(root, num_views=6)
    assert "data.train_views=2 or less: the fewest sources of a view in pair.txt is 1" in str(info.value.hint)


def test_missing_depth_folder_for_training(root: Path) -> None:
    shutil.rmtree(root / "Depths" / "scan1_train")
    with pytest.raises(DataFormatError, match=r"depth_map_0000\.pfm: depth map does not exist"):
        build(root)


def test_crop_larger_than_images(pristine: Path) -> None:
    dm = DTUDataModule(root=pristine / "dtu_test", test_scans=[1], test_crop=[1184, 1600])
    with pytest.raises(DataFormatError, match=r"crop 1184x1600 \(HxW\) is larger than the image 32x40"):
        dm.setup("test")


def test_skip_setting_flows_through_the_datamodule(root: Path, pristine: Path) -> None:
    image(root, 3, 0).unlink()
    dm = DTUDataModule(
        train_root=root, test_root=pristine / "dtu_test", train_scans=[1], val_scans=[1], test_scans=[1],
        train_lights=LIGHTS, val_lights=[3], on_bad_sample="skip", validate="quick",
    )  # fmt: skip
    with pytest.warns(BadSampleWarning, match="rect_004_0_r5000.png"):
        dm.setup("fit")
    assert len(dm.train_dataset) < 10 and len(dm.val_dataset) == 5
    dm.setup("test")
    assert len(dm.test_dataset) == 5 and isinstance(dm.test_dataset.layout, DTUTestLayout)
