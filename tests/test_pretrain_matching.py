"""The pretraining for real data (``experiment=pretrain_matching``, the ``scattered`` built-in scenes)
teaches the network to match: on held-out scattered scenes its error with the true source images is
well below its error with another sample's source images. The default ``tabletop`` scenes teach a
depth read from the pixel position instead: there the source images change nothing
(experiments/README.md, "Pretraining that matches"). Slow: the recipe's 900 steps and the main job's 300
(about 10 minutes on 2 cores)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from helpers import run_cli


def _train_and_ablate(tmp_path: Path, name: str, *overrides: str) -> dict[str, Any]:
    run_dir = tmp_path / name
    trained = run_cli(
        *overrides,
        "logger=csv",
        "test=false",
        f"hydra.run.dir={run_dir}",
    )
    assert trained.returncode == 0, trained.stderr[-3000:]
    report = tmp_path / f"{name}.json"
    # evaluated on the scattered scenes' validation split, whatever the run trained on
    ablated = run_cli(
        "sources",
        "--ckpt",
        str(run_dir / "checkpoints" / "last.ckpt"),
        "--json",
        str(report),
        "data.arrangement=scattered",
        "data.num_train_scenes=15",
        module="mscvp_lit.diagnose",
    )
    assert ablated.returncode == 0, ablated.stderr[-3000:]
    return json.loads(report.read_text())


@pytest.mark.slow
def test_scattered_scenes_teach_matching_and_tabletop_scenes_do_not(tmp_path: Path) -> None:
    # the whole recipe: at half its steps some runs had not started to match yet (experiments/README.md)
    scattered = _train_and_ablate(tmp_path, "scattered", "experiment=pretrain_matching")
    assert scattered["uses_sources"], scattered["modes"]
    assert scattered["gain_over_wrong"] > 0.25, scattered["gain_over_wrong"]
    tabletop = _train_and_ablate(tmp_path, "tabletop", "model/loss=scale_free")  # the main job's 300 steps
    assert abs(tabletop["gain_over_wrong"]) < 0.05, tabletop["gain_over_wrong"]
