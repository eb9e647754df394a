"""The packaged real-frame weights (``mscvp_lit/weights/real_frames.ckpt``): they load into the default
network and the app's test path, ``python -m mscvp_lit.reconstruct`` says what they are, and (slow, with
``../shared``) their card's held-out accuracy is what they measure."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import hydra
import pytest
import torch

from helpers import SHARED, compose_app, make_hololens_split, read_metrics, run_cli
from mscvp_lit import reconstruct

CARD = json.loads(reconstruct.PACKAGED_CARD.read_text())
HOLOLENS = SHARED / "data" / "hololens_mini"


def test_the_weights_fit_the_default_network(tmp_path: Path) -> None:
    checkpoint = torch.load(reconstruct.PACKAGED_CKPT, map_location="cpu", weights_only=True)
    net = hydra.utils.instantiate(compose_app([], tmp_path).model.net)
    expected = {f"net.{k}": v.shape for k, v in net.state_dict().items()}
    assert {k: v.shape for k, v in checkpoint["state_dict"].items()} == expected
    assert "optimizer_states" not in checkpoint  # weights only: small
    assert reconstruct.PACKAGED_CKPT.stat().st_size < 5_000_000


def test_reconstruct_names_the_weights_and_their_accuracy() -> None:
    line = reconstruct.packaged_summary(reconstruct.PACKAGED_CARD)
    held_out = CARD["held_out"]
    assert f"{held_out['mae_mm']:.0f} mm" in line and f"{held_out['constant_depth_mae_mm']:.0f} mm" in line
    assert "python -m mscvp_lit.compat convert" in line and "\n" not in line


def test_the_app_tests_a_scene_with_the_packaged_weights(tmp_path: Path) -> None:
    """``data=mvsnet_folder train=false ckpt_path=<packaged>``, as reconstruct runs it, on a generated scene."""
    synthetic = tmp_path / "synthetic"
    generated = run_cli("--out", str(synthetic), "--scenes", "1", module="mscvp_lit.data.synthetic")
    assert generated.returncode == 0, generated.stderr
    source, scene = synthetic / "dtu_test", tmp_path / "scene"
    (scene / "images").mkdir(parents=True)
    shutil.copytree(source / "Cameras", scene / "cams")
    shutil.move(scene / "cams" / "pair.txt", scene / "pair.txt")
    for index, image in enumerate(sorted((source / "Rectified" / "scan1").glob("rect_*_3_r5000.png"))):
        shutil.copy(image, scene / "images" / f"{index:08d}.png")
    run_dir = tmp_path / "run"
    result = run_cli(
        "data=mvsnet_folder",
        f"data.root={scene}",
        "train=false",
        f"ckpt_path={reconstruct.PACKAGED_CKPT}",
        "debug=smoke",
        f"hydra.run.dir={run_dir}",
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert read_metrics(run_dir)["status"] == "ok"
    assert len(list((run_dir / "depth" / "scene").glob("*.pfm"))) == 4  # debug=smoke: 4 test batches


@pytest.mark.slow
def test_the_card_accuracy_is_measured(tmp_path: Path) -> None:
    """The card's held-out MAEs, measured again: the hold-out split of the card's first command, then the
    source-view ablation (about 2 minutes on one CPU thread)."""
    if not HOLOLENS.is_dir():
        pytest.skip(f"needs {HOLOLENS}")
    split = tmp_path / "holo_split"
    make_hololens_split(HOLOLENS, split)
    report = tmp_path / "ablation.json"
    measured = run_cli(
        "sources",
        "--ckpt",
        str(reconstruct.PACKAGED_CKPT),
        "--json",
        str(report),
        "data=blendedmvs",
        f"data.root={split}",
        "data.train_resize=[128,192]",
        module="mscvp_lit.diagnose",
    )
    assert measured.returncode == 0, measured.stderr[-3000:]
    rows = {mode: values["mae"] for mode, values in json.loads(report.read_text())["modes"].items()}
    held_out = CARD["held_out"]
    assert rows["true"] == pytest.approx(held_out["mae_mm"], abs=1.0)
    assert rows["wrong"] == pytest.approx(held_out["mae_wrong_sources_mm"], abs=1.0)
    assert rows["no_parallax"] == pytest.approx(held_out["mae_no_parallax_mm"], abs=1.0)
