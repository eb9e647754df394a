"""DTU scans: the scan lists a data folder carries (``scan_list_{train,val,test}.txt``) choose the scans
unless ``data.<split>_scans`` is given; an evaluation folder is refused for training with the command that
evaluates on it; scans without a folder are one error (or one warning) listing the scans that are there."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import pytest

from helpers import SHARED, run_cli
from mscvp_lit.data import BadSampleWarning, DataFormatError, DTUDataModule
from mscvp_lit.data.datasets.dtu import DTU_TEST_SCANS, is_evaluation_folder
from mscvp_lit.data.synthetic import SyntheticParams, generate
from mscvp_lit.errors import ConfigError

PARAMS = SyntheticParams(num_scenes=2, num_views=5, num_lights=4, height=32, width=40, seed=5)
LIGHTS = [0, 3]
DTU24 = SHARED / "data" / "dtu_scan24_mini"


@pytest.fixture(scope="module")
def pristine(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two scans (scan1, scan2) in the DTU training (``dtu_train``) and evaluation (``dtu_test``) layouts."""
    return generate(tmp_path_factory.mktemp("dtu_lists") / "scenes", PARAMS)


@pytest.fixture
def train_root(pristine: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(pristine / "dtu_train", tmp_path / "dtu_train"))


@pytest.fixture
def eval_root(pristine: Path, tmp_path: Path) -> Path:
    """An evaluation-only folder like the DTU sample: Rectified/<scan>/ and Cameras/, no depth."""
    root = Path(shutil.copytree(pristine / "dtu_test", tmp_path / "dtu_test"))
    shutil.rmtree(root / "Depths")
    return root


def datamodule(root: Path, **kwargs) -> DTUDataModule:
    return DTUDataModule(root=root, train_lights=LIGHTS, validate="quick", **kwargs)


def bad_sample_messages(caught: list[warnings.WarningMessage]) -> list[str]:
    return [str(w.message) for w in caught if issubclass(w.category, BadSampleWarning)]


def test_the_test_scan_list_of_the_folder_is_used(eval_root: Path) -> None:
    listed = eval_root / "scan_list_test.txt"
    listed.write_text("scan2\n")
    dm = datamodule(eval_root)
    assert dm.scan_source("test") == (["scan2"], str(listed))
    dm.setup("test")
    assert dm.test_dataset.scans == ["scan2"]
    # an explicit data.test_scans wins over the list
    explicit = datamodule(eval_root, test_scans=[1])
    assert explicit.scan_source("test") == (["scan1"], "data.test_scans")
    explicit.setup("test")
    assert explicit.test_dataset.scans == ["scan1"]
    # without a list: the standard split, as before
    listed.unlink()
    assert datamodule(eval_root).scans["test"] == [f"scan{n}" for n in DTU_TEST_SCANS]


def test_train_and_val_lists_come_from_the_training_root(train_root: Path, eval_root: Path) -> None:
    (train_root / "scan_list_train.txt").write_text("scan1\n")
    (train_root / "scan_list_val.txt").write_text("2\n")  # a scan number reads as its name
    (eval_root / "scan_list_test.txt").write_text("scan1\nscan2\n")
    dm = datamodule(None, train_root=train_root, test_root=eval_root)
    dm.setup("fit")
    dm.setup("test")
    assert (dm.train_dataset.scans, dm.val_dataset.scans) == (["scan1"], ["scan2"])
    assert dm.test_dataset.scans == ["scan1", "scan2"]


def test_an_empty_scan_list_names_the_file_and_the_key(eval_root: Path) -> None:
    (eval_root / "scan_list_test.txt").write_text("\n")
    with pytest.raises(DataFormatError, match=r"scan_list_test\.txt: scan list is empty") as info:
        datamodule(eval_root).setup("test")
    assert "data.test_scans=[24]" in info.value.hint


@pytest.mark.parametrize("mode", ["error", "skip"])
def test_training_on_an_evaluation_folder_is_refused_with_the_command(eval_root: Path, mode: str) -> None:
    assert is_evaluation_folder(eval_root)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(ConfigError) as info:
            datamodule(eval_root, on_bad_sample=mode).setup("fit")
    message = str(info.value)
    assert message.startswith(f"data.root={eval_root} is a DTU evaluation folder")
    assert "Rectified/scan1/, Rectified/scan2/" in message
    # no scan list there and the standard test scans are not all in it: the scans to name
    assert "`train=false data.test_scans=[1,2]`" in message
    assert "on_bad_sample" not in message and bad_sample_messages(caught) == []


def test_the_refusal_with_a_scan_list_needs_only_train_false(eval_root: Path) -> None:
    (eval_root / "scan_list_test.txt").write_text("scan2\n")
    with pytest.raises(ConfigError) as info:
        datamodule(eval_root).setup("fit")
    message = str(info.value)
    assert "evaluate on it with `train=false` (the test scans of" in message
    assert f"{eval_root / 'scan_list_test.txt'}: scan2" in message and "data.test_scans" not in message


def test_a_training_folder_is_not_an_evaluation_folder(train_root: Path) -> None:
    assert not is_evaluation_folder(train_root)
    dm = datamodule(train_root, train_scans=[1], val_scans=[2])
    dm.setup("fit")
    assert dm.train_dataset.scans == ["scan1"]


def test_scans_without_a_folder_are_skipped_in_one_warning(train_root: Path) -> None:
    dm = datamodule(train_root, train_scans=[1, 77, 78], val_scans=[2], on_bad_sample="skip")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        dm.setup("fit")
    messages = bad_sample_messages(caught)
    assert len(messages) == 1, messages
    assert messages[0].startswith("DTUDataModule.train: skipping 2 scans (scan77, scan78): ")
    assert "0 sample(s)" not in messages[0]
    assert dm.train_dataset.scans == ["scan1"]


def test_when_no_scan_has_a_folder_skipping_does_not_help(train_root: Path) -> None:
    dm = datamodule(train_root, train_scans=[77, 78], val_scans=[2], on_bad_sample="skip")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(DataFormatError) as info:
            dm.setup("fit")
    assert bad_sample_messages(caught) == []
    assert "scan 'scan77': folder does not exist; nor do those of 1 more of the 2 scans (scan78)" in str(
        info.value
    )
    hint = info.value.hint
    assert f"the scans come from data.train_scans, but {train_root} holds scan1, scan2" in hint
    assert "data.train_scans=[1,2]" in hint and "on_bad_sample" not in hint


@pytest.mark.skipif(not DTU24.is_dir(), reason="../shared/data/dtu_scan24_mini is absent")
def test_the_dtu_sample_tests_scan24_from_its_own_list() -> None:
    dm = DTUDataModule(root=DTU24, validate="quick", test_resize=[128, 160])
    assert dm.scan_source("test") == (["scan24"], str(DTU24 / "scan_list_test.txt"))
    dm.setup("test")
    assert dm.test_dataset.scans == ["scan24"]


@pytest.mark.skipif(not DTU24.is_dir(), reason="../shared/data/dtu_scan24_mini is absent")
def test_training_on_the_dtu_sample_is_one_clear_refusal(tmp_path: Path) -> None:
    result = run_cli("data=dtu", f"data.root={DTU24}", "debug=smoke", f"hydra.run.dir={tmp_path}")
    assert result.returncode == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("mscvp_lit: error:")]
    assert len(errors) == 1 and "Traceback" not in result.stderr, result.stderr[-3000:]
    assert f"data.root={DTU24} is a DTU evaluation folder" in errors[0]
    assert "evaluate on it with `train=false`" in errors[0]
    assert "skipping" not in result.stderr + result.stdout and "on_bad_sample" not in errors[0]
