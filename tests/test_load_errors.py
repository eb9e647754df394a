"""Data problems are found before training where they can be, and the ones only loading shows follow
``on_bad_sample``; every one names the file and the fix."""

from __future__ import annotations

import shutil
import struct
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
from torch.utils.data import DataLoader

from mscvp_lit.app.messages import user_message
from mscvp_lit.app.preflight import check_levels
from mscvp_lit.data import BadSampleWarning, DataFormatError, DTUTrainLayout, MVSDataset
from mscvp_lit.data.synthetic import SyntheticParams, generate
from mscvp_lit.errors import ConfigError
from mscvp_lit.formats import read_image_size, read_pair_file, write_pfm

PARAMS = SyntheticParams(num_scenes=1, num_views=5, num_lights=4, height=32, width=40, seed=5)


@pytest.fixture(scope="module")
def pristine(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return generate(tmp_path_factory.mktemp("load") / "scenes", PARAMS)


@pytest.fixture
def root(pristine: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(pristine / "dtu_train", tmp_path / "dtu_train"))


def dataset(root: Path, mode: str = "error") -> MVSDataset:
    return MVSDataset(
        DTUTrainLayout(root, (0,)),
        ["scan1"],
        3,
        on_bad_sample=mode,
        validate="quick",
        name="X.train",
        config_prefix="data.train_",
    )


def poison_depth(root: Path, view: int) -> Path:
    path = root / "Depths" / "scan1_train" / f"depth_map_{view:04d}.pfm"
    write_pfm(path, np.full((32, 40), np.nan, np.float32))
    return path


def test_jpeg_size_found_past_large_metadata(tmp_path: Path) -> None:
    ok, encoded = cv2.imencode(".jpg", np.zeros((37, 53, 3), np.uint8))
    assert ok
    data = encoded.tobytes()
    # three 60 KiB APP2 segments (as a large ICC profile) put the frame header beyond 64 KiB
    app = b"".join(b"\xff\xe2" + struct.pack(">H", 60000) + bytes(59998) for _ in range(3))
    path = tmp_path / "big_exif.jpg"
    path.write_bytes(data[:2] + app + data[2:])
    assert read_image_size(path) == (37, 53)
    assert cv2.imread(str(path)).shape[:2] == (37, 53)


def test_source_listed_twice_names_file_and_line(tmp_path: Path) -> None:
    path = tmp_path / "pair.txt"
    path.write_text("2\n0\n2 1 5.0 1 4.0\n1\n1 0 5.0\n")
    with pytest.raises(DataFormatError, match=r"pair\.txt:3: view 0 lists source view 1 twice"):
        read_pair_file(path)


def test_load_time_error_raises_in_error_mode_also_from_workers(root: Path) -> None:
    data = dataset(root)
    bad = poison_depth(root, data.samples[0].view_ids[0])
    with pytest.raises(DataFormatError, match="NaN") as info:
        data[0]
    assert info.value.path == bad
    with pytest.raises(DataFormatError) as info:  # a worker's error keeps its type and file
        next(iter(DataLoader(data, batch_size=1, num_workers=1)))
    assert info.value.path == bad and "NaN/inf" in info.value.problem


def test_load_time_error_skips_the_sample_in_skip_mode(root: Path) -> None:
    data = dataset(root, "skip")
    bad = poison_depth(root, data.samples[0].view_ids[0])
    with pytest.warns(BadSampleWarning, match=rf"skipping sample scan1/view\d+: {bad}"):
        item = data[0]
    assert int(item["view_ids"][0]) == data.samples[1].view_ids[0]
    assert np.isfinite(item["depth"].numpy()).all()


def test_worker_message_form_recovers_path_and_line() -> None:
    text = (
        "Caught DataFormatError in DataLoader worker process 0.\nOriginal Traceback (most recent call last):\n"
        '  File "x.py", line 3, in f\nmscvp_lit.errors.DataFormatError: /d/pair.txt:7: view 3 is bad'
    )
    err = DataFormatError(text)
    assert (err.path, err.line, err.problem) == (Path("/d/pair.txt"), 7, "view 3 is bad")


def test_too_many_levels_for_the_test_images_is_a_config_error() -> None:
    sized = SimpleNamespace(output_sizes=lambda: {(48, 64)})
    datamodule = SimpleNamespace(train_dataset=sized, val_dataset=sized, test_dataset=sized)
    model = SimpleNamespace(net=SimpleNamespace(num_levels=3), test_num_levels=6)
    check_levels(datamodule, model, ["train", "val"])
    with pytest.raises(ConfigError, match=r"model\.test_num_levels=6 is too many .* test images \(64x48\)"):
        check_levels(datamodule, model, ["train", "val", "test"])


def test_user_message_is_one_paragraph_with_the_fix(tmp_path: Path) -> None:
    err = DataFormatError(
        tmp_path / "pair.txt", "view 9 has 2 source views, 4 needed", 12, hint="use fewer views"
    )
    message = user_message(err, tmp_path / "on_exception.ckpt")
    assert "\n" not in message
    assert f"{tmp_path / 'pair.txt'}:12: view 9" in message and "To fix: use fewer views" in message
    assert f"resume with ckpt_path={tmp_path / 'on_exception.ckpt'}" in message


def test_a_data_setting_that_cannot_work_is_a_config_error() -> None:
    from mscvp_lit.app.preflight import check_run_inputs

    class NoScans:
        def prepare_data(self) -> None:
            pass

        def setup(self, stage: str) -> None:
            raise ValueError("X.train: the scan list is empty")

    with pytest.raises(ConfigError, match=r"data: X\.train: the scan list is empty"):
        check_run_inputs(NoScans(), SimpleNamespace(), [], train=True, test=False)
