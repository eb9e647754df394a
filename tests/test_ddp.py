"""Lightning DDP on the CPU (gloo): two processes give the same loss as one process on the same global batch."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from helpers import run_cli

COMMON = [
    "debug=smoke",
    "test=false",
    "trainer.limit_train_batches=2",
    "trainer.limit_val_batches=0",
    "trainer.max_epochs=1",
    "data.shuffle=false",
    "logger=csv",
]


def _step_losses(run_dir: Path) -> list[float]:
    rows = list(csv.DictReader((run_dir / "csv" / "metrics.csv").open()))
    return [float(r["train/loss"]) for r in rows if r.get("train/loss")]


@pytest.mark.slow
def test_ddp_two_cpu_processes_match_one_process(tmp_path: Path) -> None:
    single = tmp_path / "single"
    result = run_cli(*COMMON, "data.batch_size=2", f"hydra.run.dir={single}")
    assert result.returncode == 0, (result.stdout + result.stderr)[-4000:]
    ddp = tmp_path / "ddp"
    result = run_cli(
        *COMMON,
        "trainer=ddp",
        "trainer.accelerator=cpu",
        "trainer.devices=2",
        "trainer.sync_batchnorm=true",
        "data.batch_size=1",
        f"hydra.run.dir={ddp}",
        timeout=900,
    )
    assert result.returncode == 0, (result.stdout + result.stderr)[-4000:]
    single_losses, ddp_losses = _step_losses(single), _step_losses(ddp)
    assert len(single_losses) == len(ddp_losses) == 2
    # the first step sees identical weights and the same two samples: same loss up to reduction order
    assert ddp_losses[0] == pytest.approx(single_losses[0], rel=1e-3)
    assert ddp_losses[1] == pytest.approx(single_losses[1], rel=5e-2)
