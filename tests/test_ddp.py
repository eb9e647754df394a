"""Lightning DDP on the CPU (gloo): two processes log the loss of the global batch that one process sees."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from helpers import SUBPROCESS_TIMEOUT_S, run_cli

# A two-sample training set (one scene, two views, one light): Lightning always shuffles training data
# through its DistributedSampler, and with two samples the first global batch holds both whatever the
# order. A vanishing learning rate keeps the weights fixed, and BatchNorm normalises each single-sample
# batch the same way in both runs (SyncBatchNorm would need a GPU).
COMMON = [
    "debug=smoke",
    "test=false",
    "trainer.limit_val_batches=0",
    "trainer.max_epochs=1",
    "data.batch_size=1",
    "data.num_train_scenes=1",
    "data.num_views=2",
    "data.train_lights=[0]",
    "data.train_views=2",
    "data.val_views=2",
    "data.test_views=2",
    "model.optimizer.lr=1e-12",
    "logger=csv",
]


def _step_losses(run_dir: Path) -> list[float]:
    rows = list(csv.DictReader((run_dir / "csv" / "metrics.csv").open()))
    return [float(r["train/loss"]) for r in rows if r.get("train/loss")]


@pytest.mark.slow
def test_ddp_two_cpu_processes_match_one_process(tmp_path: Path) -> None:
    single = tmp_path / "single"
    result = run_cli(
        *COMMON, "data.shuffle=false", "trainer.limit_train_batches=2", f"hydra.run.dir={single}"
    )
    assert result.returncode == 0, (result.stdout + result.stderr)[-4000:]
    ddp = tmp_path / "ddp"
    result = run_cli(
        *COMMON,
        "trainer=ddp",
        "trainer.accelerator=cpu",
        "trainer.devices=2",
        "trainer.limit_train_batches=1",
        f"hydra.run.dir={ddp}",
        timeout=SUBPROCESS_TIMEOUT_S,
    )
    assert result.returncode == 0, (result.stdout + result.stderr)[-4000:]
    per_sample, per_global_batch = _step_losses(single), _step_losses(ddp)
    assert len(per_sample) == 2 and len(per_global_batch) == 1
    assert per_sample[0] != pytest.approx(per_sample[1], rel=1e-4), (
        "samples must differ for the check to bite"
    )
    assert per_global_batch[0] == pytest.approx(sum(per_sample) / 2, rel=1e-4)
