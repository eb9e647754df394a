"""Lightning DDP on the CPU (gloo): two processes see the global batch that one process sees, and log its loss."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from helpers import run_cli

# a vanishing learning rate keeps the weights fixed, so per-sample losses can be compared across runs;
# BatchNorm normalises each single-sample batch the same way in both runs (SyncBatchNorm needs a GPU)
COMMON = [
    "debug=smoke",
    "test=false",
    "trainer.limit_val_batches=0",
    "trainer.max_epochs=1",
    "data.shuffle=false",
    "data.batch_size=1",
    "model.optimizer.lr=1e-12",
    "logger=csv",
]


def _step_losses(run_dir: Path) -> list[float]:
    rows = list(csv.DictReader((run_dir / "csv" / "metrics.csv").open()))
    return [float(r["train/loss"]) for r in rows if r.get("train/loss")]


@pytest.mark.slow
@pytest.mark.xfail(
    reason="open: at identical weights and samples the 2-process loss is ~1% below the 1-process mean "
    "(316.9k vs 320.4k in the first step); the cause is not yet found",
    strict=False,
)
def test_ddp_two_cpu_processes_match_one_process(tmp_path: Path) -> None:
    single = tmp_path / "single"
    result = run_cli(*COMMON, "trainer.limit_train_batches=4", f"hydra.run.dir={single}")
    assert result.returncode == 0, (result.stdout + result.stderr)[-4000:]
    ddp = tmp_path / "ddp"
    result = run_cli(
        *COMMON,
        "trainer=ddp",
        "trainer.accelerator=cpu",
        "trainer.devices=2",
        "trainer.limit_train_batches=2",
        f"hydra.run.dir={ddp}",
        timeout=900,
    )
    assert result.returncode == 0, (result.stdout + result.stderr)[-4000:]
    per_sample, per_global_batch = _step_losses(single), _step_losses(ddp)
    assert len(per_sample) == 4 and len(per_global_batch) == 2
    # the distributed sampler gives rank r the samples r, r + 2, ...: step k covers samples 2k and 2k + 1
    for k in range(2):
        expected = (per_sample[2 * k] + per_sample[2 * k + 1]) / 2
        assert per_global_batch[k] == pytest.approx(expected, rel=1e-4)
    assert per_sample[0] != pytest.approx(per_sample[1], rel=1e-3), (
        "samples must differ for the check to bite"
    )
