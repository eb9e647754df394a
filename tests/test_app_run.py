"""The app end to end on the CPU: smoke fit, resume from last.ckpt, test only, and the learning check."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import torch

from helpers import SMALL_SMOKE, read_metrics, run_cli


def _assert_ok(result, run_dir: Path) -> dict:
    assert result.returncode == 0, (result.stdout + result.stderr)[-4000:]
    metrics = read_metrics(run_dir)
    assert metrics["status"] == "ok"
    return metrics


def test_smoke_fit_resume_then_test(tmp_path: Path) -> None:
    first = tmp_path / "fit"
    metrics = _assert_ok(run_cli(*SMALL_SMOKE, f"hydra.run.dir={first}"), first)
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
    # the smoke run tests enough views for its fusion preset: a cloud with points, evaluated
    clouds = json.loads((first / "pointcloud_metrics.json").read_text())
    fusion, scans = clouds["fusion"], clouds["scans"]
    assert scans and all(s["num_views"] > fusion["min_views"] for s in scans.values()), clouds
    assert all(s["num_points"] > 0 for s in scans.values()), clouds
    for key in ("test/acc", "test/comp", "test/overall"):
        assert metrics["metrics"][key] is not None and math.isfinite(metrics["metrics"][key]), key

    resumed = tmp_path / "resume"
    # the best-by-val callback writes nothing in the resumed run: last.ckpt must not depend on it
    # (Lightning's own save_last copy is written only when the monitored metric improves)
    metrics = _assert_ok(
        run_cli(
            *SMALL_SMOKE,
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
        run_cli(*SMALL_SMOKE, "train=false", f"ckpt_path={last}", f"hydra.run.dir={evaluated}"), evaluated
    )
    assert metrics["global_step"] == 0 or metrics["global_step"] == steps_first
    assert not (evaluated / "checkpoints").exists()
    assert math.isfinite(metrics["metrics"]["test/mae"])


@pytest.mark.parametrize("logger", ["csv", "tensorboard", "wandb"])
def test_loggers_write_under_the_run_dir(tmp_path: Path, logger: str) -> None:
    run_dir = tmp_path / logger
    _assert_ok(run_cli(*SMALL_SMOKE, f"logger={logger}", "test=false", f"hydra.run.dir={run_dir}"), run_dir)
    expected = {"csv": "csv", "tensorboard": "tensorboard", "wandb": "wandb"}[logger]
    assert (run_dir / expected).is_dir(), sorted(p.name for p in run_dir.iterdir())
    assert not (Path.cwd() / "lightning_logs").exists()


# Seeds 0-4 of the main job at commit 1e098d7 (2-core Intel Xeon, AVX-512/AMX): test MAE 21.9, 22.2,
# 26.4, 25.1, 22.1 mm trained against 110.5, 106.4, 96.8, 105.1, 105.9 untrained, i.e. 0.20-0.27 of the
# untrained error (seed 42: 0.22; 23.1 mm on an AMD EPYC with AVX2 only). Half is a margin of ~1.8x on
# the worst seed. The two runs take ~3 minutes on two idle cores, so this is a slow test; .ci/run runs it.
LEARNING_MARGIN = 0.5


@pytest.mark.slow
def test_main_job_learns(tmp_path: Path) -> None:
    """The default job (no arguments) must end with a test depth error below half the untrained one."""
    before = tmp_path / "before"
    untrained = _assert_ok(run_cli("train=false", "logger=csv", f"hydra.run.dir={before}"), before)
    after = tmp_path / "after"
    trained = _assert_ok(run_cli(f"hydra.run.dir={after}"), after)
    mae_before = untrained["metrics"]["test/mae"]
    mae_after = trained["metrics"]["test/mae"]
    assert mae_after < LEARNING_MARGIN * mae_before, (mae_before, mae_after)
    for key in ("test/acc", "test/comp", "test/overall"):
        assert trained["metrics"].get(key) is not None, key
    assert (after / "points").is_dir()


def test_bf16_mixed_precision_gives_finite_outputs(tmp_path: Path) -> None:
    """``trainer.precision=bf16-mixed`` on the CPU (16-mixed needs a GPU, see scripts/gpu_check.sh).

    oneDNN is capped below its bf16 kernels (what every CPU without AVX512-BF16 / AMX runs), so the run
    takes the same path and time on any CPU: at 48x32 it stays small although bf16 is emulated, and the
    app must say that it is.
    """
    run_dir = tmp_path / "bf16"
    size = "[32,48]"
    result = run_cli(
        "debug=smoke",
        "trainer.precision=bf16-mixed",
        "trainer.limit_train_batches=2",
        f"data.train_resize={size}",
        f"data.val_resize={size}",
        f"data.test_resize={size}",
        f"hydra.run.dir={run_dir}",
        extra_env={"ONEDNN_MAX_CPU_ISA": "AVX2"},
    )
    metrics = _assert_ok(result, run_dir)
    for key in ("test/mae", "test/rmse"):
        assert metrics["metrics"][key] is not None and math.isfinite(metrics["metrics"][key]), key
    assert "this CPU has no bf16 instructions" in result.stdout + result.stderr
