"""A training run killed mid-epoch resumes from last.ckpt with the same step count and LR schedule."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from helpers import REPO, cli_env, read_metrics, run_cli


@pytest.mark.slow
def test_killed_run_resumes_from_last_checkpoint(tmp_path: Path) -> None:
    run_dir = tmp_path / "killed"
    common = [
        "debug=smoke",
        "trainer.limit_train_batches=6",
        "trainer.max_epochs=3",
        "callbacks.last_checkpoint.every_n_train_steps=2",
        "model.scheduler.milestones=[1,2]",
    ]
    proc = subprocess.Popen(
        [sys.executable, "-m", "mscvp_lit", *common, f"hydra.run.dir={run_dir}"],
        cwd=REPO,
        env=cli_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    last = run_dir / "checkpoints" / "last.ckpt"
    deadline = time.monotonic() + 300
    killed_at = None
    while time.monotonic() < deadline and proc.poll() is None:
        if last.is_file():
            try:
                state = torch.load(last, map_location="cpu", weights_only=False)
            except Exception:  # being written
                time.sleep(0.2)
                continue
            if state["global_step"] >= 8:  # inside the second epoch
                proc.send_signal(signal.SIGKILL)
                killed_at = state["global_step"]
                break
        time.sleep(0.2)
    proc.wait(timeout=60)
    assert killed_at is not None, "the run finished or stalled before a mid-epoch checkpoint appeared"
    state = torch.load(last, map_location="cpu", weights_only=False)
    assert state["global_step"] % 6 != 0, "checkpoint is not mid-epoch"

    resumed_dir = tmp_path / "resumed"
    result = run_cli(*common, f"ckpt_path={last}", "test=false", f"hydra.run.dir={resumed_dir}")
    assert result.returncode == 0, (result.stdout + result.stderr)[-4000:]
    metrics = read_metrics(resumed_dir)
    assert metrics["global_step"] == 18
    final = torch.load(resumed_dir / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=False)
    scheduler = final["lr_schedulers"][0]
    assert scheduler["last_epoch"] == 3
    lr = final["optimizer_states"][0]["param_groups"][0]["lr"]
    assert abs(lr - 1e-3 * 0.25) < 1e-12
