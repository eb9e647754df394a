"""The device scripts under scripts/: their refusals on a machine without CUDA or data, and the table
of source-view ablations that scripts/gpu_real_frames.sh prints (scripts/ablation_table.py)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from helpers import REPO

SCRIPTS = REPO / "scripts"


def _ablation(true: float, wrong: float, no_parallax: float, entropy: list[float]) -> dict[str, object]:
    stages = [{"entropy": e, "band": 100.0, "band_rel": 0.1} for e in entropy]
    modes = {
        name: {"mae": mae, "stage_mae": [mae] * len(entropy), "stages": stages}
        for name, mae in (("true", true), ("wrong", wrong), ("no_parallax", no_parallax))
    }
    gain = 1.0 - true / wrong
    return {
        "samples": 15,
        "modes": modes,
        "gain_over_wrong": gain,
        "uses_sources": gain >= 0.15 and true < no_parallax,
    }


def _table(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, str(SCRIPTS / "ablation_table.py"), *args],
        capture_output=True,
        text=True,
        check=False,
    )


def _script(name: str, **env: str) -> subprocess.CompletedProcess[str]:
    full_env = {**os.environ, "PY": sys.executable, **env}
    return subprocess.run(
        ["bash", str(SCRIPTS / name)], env=full_env, capture_output=True, text=True, timeout=120, check=False
    )


def test_the_ablation_table_has_a_row_per_checkpoint_in_step_order(tmp_path: Path) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "step001000.json").write_text(json.dumps(_ablation(426.0, 705.0, 734.0, [0.89, 0.86, 0.91])))
    (run / "step000500.json").write_text(json.dumps(_ablation(690.0, 700.0, 720.0, [0.9, 0.9, 0.9])))
    empty = tmp_path / "empty"
    empty.mkdir()
    done = _table(f"scale_free={run}", f"paper={empty}")
    assert done.returncode == 0, done.stderr
    rows = [line for line in done.stdout.splitlines() if line.startswith("| scale_free")]
    assert rows == [
        "| scale_free | step000500 | 690 | 700 | 720 | 1.4 % | no | 0.90, 0.90, 0.90 |",
        "| scale_free | step001000 | 426 | 705 | 734 | 39.6 % | yes | 0.89, 0.86, 0.91 |",
    ]
    assert f"| paper | no ablation JSON in {empty}" in done.stdout


def test_the_ablation_table_wants_label_equals_folder() -> None:
    done = _table("just-a-folder")
    assert done.returncode == 2 and "LABEL=DIR" in done.stderr


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a CUDA device")
@pytest.mark.parametrize("script", ["gpu_check.sh", "gpu_real_frames.sh"])
def test_a_device_script_refuses_a_machine_without_cuda(script: str, tmp_path: Path) -> None:
    done = _script(script, OUT=str(tmp_path / "out"))
    assert done.returncode == 2 and "no CUDA device" in done.stderr, done.stderr


def test_the_real_frames_script_names_missing_data(tmp_path: Path) -> None:
    done = _script("gpu_real_frames.sh", DATA=str(tmp_path / "nowhere"))
    assert done.returncode == 2 and f"no hololens_mini data at {tmp_path / 'nowhere'}" in done.stderr, (
        done.stderr
    )


def test_the_real_frames_script_keeps_a_folder_it_did_not_write(tmp_path: Path) -> None:
    data = tmp_path / "data"
    data.mkdir()
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "keep.txt").write_text("user data")
    done = _script("gpu_real_frames.sh", DATA=str(data), OUT=str(mine), CUDA="0")
    assert done.returncode == 2 and f"OUT={mine} exists" in done.stderr, done.stderr
    assert (mine / "keep.txt").read_text() == "user data"
