"""The app end to end on the CPU: smoke fit, resume from last.ckpt, test only, and the learning check."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch

from helpers import read_metrics, run_cli


def _assert_ok(result, run_dir: Path) -> dict:
    assert result.returncode == 0, (result.stdout + result.stderr)[-4000:]
    metrics = read_metrics(run_dir)
    assert metrics["status"] == "ok"
    return metrics


def test_smoke_fit_resume_then_test(tmp_path: Path) -> None:
    first = tmp_path / "fit"
    metrics = _assert_ok(run_cli("debug=smoke", f"hydra.run.dir={first}"), first)
    last = first / "checkpoints" / "last.ckpt"
    assert last.is_file()
    assert (first / "config_resolved.yaml").is_file()
    assert (first / ".hydra" / "config.yaml").is_file()
    steps_first = metrics["global_step"]
    assert steps_first > 0
    assert metrics["metrics"], "no metrics recorded"
    for key in ("test/mae", "test/rmse", "test/abs_rel", "test/thres2mm"):
        assert metrics["metrics"][key] is not None and math.isfinite(metrics["metrics"][key]), key
    assert metrics["peak_memory_bytes"] > 0 and metrics["wall_time_s"] > 0

    resumed = tmp_path / "resume"
    # the best-by-val callback writes nothing in the resumed run: last.ckpt must not depend on it
    # (Lightning's own save_last copy is written only when the monitored metric improves)
    metrics = _assert_ok(
        run_cli(
            "debug=smoke",
            "trainer.max_epochs=2",
            "callbacks.model_checkpoint.save_top_k=0",
            f"ckpt_path={last}",
            f"hydra.run.dir={resumed}",
        ),
        resumed,
    )
    assert metrics["global_step"] == 2 * steps_first
    state = torch.load(resumed / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=False)
    assert state["epoch"] == 1 and state["global_step"] == 2 * steps_first
    assert all(torch.isfinite(v).all() for v in state["state_dict"].values() if v.is_floating_point())

    evaluated = tmp_path / "test_only"
    metrics = _assert_ok(
        run_cli("debug=smoke", "train=false", f"ckpt_path={last}", f"hydra.run.dir={evaluated}"), evaluated
    )
    assert metrics["global_step"] == 0 or metrics["global_step"] == steps_first
    assert not (evaluated / "checkpoints").exists()
    assert math.isfinite(metrics["metrics"]["test/mae"])


@pytest.mark.parametrize("logger", ["csv", "tensorboard", "wandb"])
def test_loggers_write_under_the_run_dir(tmp_path: Path, logger: str) -> None:
    run_dir = tmp_path / logger
    _assert_ok(run_cli("debug=smoke", f"logger={logger}", "test=false", f"hydra.run.dir={run_dir}"), run_dir)
    expected = {"csv": "csv", "tensorboard": "tensorboard", "wandb": "wandb"}[logger]
    assert (run_dir / expected).is_dir(), sorted(p.name for p in run_dir.iterdir())
    assert not (Path.cwd() / "lightning_logs").exists()


def test_main_job_learns(tmp_path: Path) -> None:
    """The default job (no arguments) must end with a test depth error below half the untrained one."""
    before = tmp_path / "before"
    untrained = _assert_ok(run_cli("train=false", "logger=csv", f"hydra.run.dir={before}"), before)
    after = tmp_path / "after"
    trained = _assert_ok(run_cli(f"hydra.run.dir={after}", timeout=900), after)
    mae_before = untrained["metrics"]["test/mae"]
    mae_after = trained["metrics"]["test/mae"]
    assert mae_after < 0.5 * mae_before, (mae_before, mae_after)
    for key in ("test/acc", "test/comp", "test/overall"):
        assert trained["metrics"].get(key) is not None, key
    assert (after / "points").is_dir()


def test_bf16_mixed_precision_gives_finite_outputs(tmp_path: Path) -> None:
    """``trainer.precision=bf16-mixed`` (CPU autocast here; 16-mixed needs a GPU, see scripts/gpu_check.sh)."""
    run_dir = tmp_path / "bf16"
    metrics = _assert_ok(
        run_cli(
            "debug=smoke",
            "trainer.precision=bf16-mixed",
            "trainer.limit_train_batches=2",
            f"hydra.run.dir={run_dir}",
        ),
        run_dir,
    )
    for key in ("test/mae", "test/rmse"):
        assert metrics["metrics"][key] is not None and math.isfinite(metrics["metrics"][key]), key
