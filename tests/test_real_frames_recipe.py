"""The real-data default (model/loss=scale_free) against the paper's loss on held-out real hand-held
frames (../shared/data/hololens_mini): the paper's loss collapses a stage's softmax, the scale-free
loss keeps every stage's distribution wide and ends with a lower validation error
(experiments/README.md, "Learning on real hand-held frames")."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from helpers import SUBPROCESS_TIMEOUT_S, make_hololens_split, read_metrics, run_cli

STEPS = 150


def _train(root: Path, run_dir: Path, *overrides: str) -> dict[str, Any]:
    result = run_cli(
        "data=blendedmvs",
        f"data.root={root}",
        "data.train_resize=[64,96]",
        "data.batch_size=1",
        "data.num_workers=0",
        f"+trainer.max_steps={STEPS}",
        "trainer.check_val_every_n_epoch=null",
        f"+trainer.val_check_interval={STEPS}",
        "test=false",
        "logger=csv",
        f"hydra.run.dir={run_dir}",
        *overrides,
        timeout=SUBPROCESS_TIMEOUT_S,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return read_metrics(run_dir)["metrics"]


@pytest.mark.slow
def test_scale_free_keeps_every_stage_wide_and_beats_the_paper_loss(shared_dir: Path, tmp_path: Path) -> None:
    root = tmp_path / "split"
    make_hololens_split(shared_dir / "data" / "hololens_mini", root)
    scale_free = _train(root, tmp_path / "scale_free")  # the data's default loss
    paper = _train(root, tmp_path / "paper", "model/loss=paper")
    stages = range(3)
    # at this size and budget the paper's loss has not collapsed yet (its lowest stage entropy was 0.060
    # at commit bf8182c; the collapse to 0.001 was measured at 128x192), so only the scale-free side of
    # the entropy claim is asserted
    assert min(scale_free[f"val/stage{i}/entropy"] for i in stages) > 0.05, scale_free
    assert scale_free["val/mae"] < paper["val/mae"], (scale_free["val/mae"], paper["val/mae"])
