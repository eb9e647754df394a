"""Table sweeps launched as a user launches them: ``python -m mscvp_lit -m ...`` in a subprocess."""

from __future__ import annotations

import csv
import json
import math
import os
import re
import subprocess
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.utils import get_class
from omegaconf import OmegaConf

from helpers import SMALL_SMOKE, SUBPROCESS_TIMEOUT_S

REPO = Path(__file__).resolve().parents[1]
CONF_DIR = REPO / "conf"


def run_app(args: Sequence[str], timeout: float = SUBPROCESS_TIMEOUT_S) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "WANDB_MODE": "offline", "PYTHONWARNINGS": "ignore"}
    return subprocess.run(
        [sys.executable, "-m", "mscvp_lit", *args],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def run_collector(sweep_dir: Path, table: str) -> list[dict[str, str]]:
    result = subprocess.run(
        [sys.executable, "-m", "mscvp_lit.tables", "collect", str(sweep_dir)],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    return list(csv.DictReader((sweep_dir / f"{table}.csv").read_text().splitlines()))


def job_dirs(sweep_dir: Path) -> list[Path]:
    return sorted(p.parent.parent for p in sweep_dir.glob("*/.hydra/config.yaml"))


def assert_ok(result: subprocess.CompletedProcess[str], sweep_dir: Path) -> None:
    failed = []
    for job in job_dirs(sweep_dir):
        metrics = job / "metrics.json"
        status = (
            json.loads(metrics.read_text()) if metrics.is_file() else {"status": "missing", "error": None}
        )
        if status["status"] != "ok":
            failed.append(f"{job.name}: {status['status']} {status['error']}")
    assert result.returncode == 0 and not failed, "\n".join([*failed, result.stderr[-3000:]])


@pytest.fixture()
def fresh_hydra() -> Iterator[None]:
    GlobalHydra.instance().clear()
    yield
    GlobalHydra.instance().clear()


# ----------------------------------------------------------------------------- launchers


@pytest.mark.parametrize("launcher", ["basic", "local"])
def test_a_glob_matching_nothing_launches_no_job(launcher: str, tmp_path: Path) -> None:
    sweep_dir = tmp_path / "sweep"
    result = run_app(
        ["-m", "experiment=glob(nomatch*)", f"hydra/launcher={launcher}", f"hydra.sweep.dir={sweep_dir}"],
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert "launching 0 jobs" in (result.stderr + result.stdout).lower()
    assert (sweep_dir / "multirun.yaml").is_file()
    assert job_dirs(sweep_dir) == []


@pytest.mark.parametrize(("trainer", "devices"), [("gpu", 1), ("ddp", 2)])
def test_slurm_launcher_starts_one_task_per_device(trainer: str, devices: int, fresh_hydra: None) -> None:
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(
            "main",
            overrides=["table=table3", "hydra/launcher=slurm", f"trainer={trainer}", "trainer.num_nodes=2"],
            return_hydra_config=True,
        )
    launcher = OmegaConf.to_container(cfg.hydra.launcher, resolve=True)
    assert isinstance(launcher, dict)
    assert get_class(str(launcher["_target_"])).__name__ == "SlurmLauncher"
    assert (launcher["tasks_per_node"], launcher["gpus_per_node"], launcher["nodes"]) == (devices, devices, 2)
    assert str(launcher["submitit_folder"]) == f"{cfg.hydra.sweep.dir}/.submitit/%j"


def test_local_launcher_runs_jobs_in_parallel_processes(fresh_hydra: None) -> None:
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(
            "main", overrides=["hydra/launcher=local", "hydra.launcher.n_jobs=3"], return_hydra_config=True
        )
    assert get_class(cfg.hydra.launcher._target_).__name__ == "JoblibLauncher"
    assert (cfg.hydra.launcher.n_jobs, cfg.hydra.launcher.prefer) == (3, "processes")
    # one device per job, so Lightning never re-runs the multirun command line for DDP
    assert cfg.trainer.devices == 1


@pytest.mark.slow
def test_table4_sweep_launches_its_ten_jobs_in_order(tmp_path: Path) -> None:
    """Jobs that stop at config validation (nothing to do) still get their dirs: count and order them."""
    sweep_dir = tmp_path / "table4"
    result = run_app(["-m", "table=table4", "train=false", "test=false", f"hydra.sweep.dir={sweep_dir}"])
    # every row failed: the end-of-sweep report lists them and the exit status says so
    assert result.returncode == 1, result.stderr[-3000:]
    assert "0 ok, 10 failed, 0 not run" in result.stdout, result.stdout[-3000:]
    assert "sweep.skip_done=true" in result.stdout
    launched = re.findall(r"#(\d+) : experiment=(\S+)", result.stdout + result.stderr)
    order = [name for _, name in sorted((int(i), name) for i, name in launched)]
    assert len(order) == 10
    assert order[:2] == ["table4_train_40x32", "table4_train_20x16"]
    assert sorted(order[2:]) == sorted(p.stem for p in (CONF_DIR / "experiment").glob("table4_eval_*.yaml"))
    assert [job.name for job in job_dirs(sweep_dir)] == sorted(f"{name}_seed42" for name in order)
    for job in job_dirs(sweep_dir):
        record = json.loads((job / "metrics.json").read_text())
        assert (record["status"], record["experiment"]) == ("failed", job.name.rsplit("_seed", 1)[0])
        assert "nothing to do" in record["error"]


# ----------------------------------------------------------------------------- real sweeps


def test_table3_smoke_sweep_fills_all_six_rows(tmp_path: Path) -> None:
    """``-m table=table3 debug=smoke`` (made smaller): six jobs in the paper's order, collected into six rows."""
    sweep_dir = tmp_path / "table3"
    result = run_app(["-m", "table=table3", *SMALL_SMOKE, f"hydra.sweep.dir={sweep_dir}"])
    assert_ok(result, sweep_dir)
    names = [job.name for job in job_dirs(sweep_dir)]
    assert names == [
        "0_ablation_cvp_seed42",
        "1_ablation_ms_seed42",
        "2_ablation_u2net_seed42",
        "3_ablation_ms_auf_seed42",
        "4_ablation_ms_u2net_seed42",
        "5_ablation_ours_seed42",
    ]
    rows = run_collector(sweep_dir, "table3")
    assert [row["experiment"] for row in rows] == [
        name.split("_", 1)[1].rsplit("_seed", 1)[0] for name in names
    ]
    for row in rows:
        assert row["status"] == "ok", row
        assert math.isfinite(float(row["mae_mean"])), row
        assert row["acc_paper"] and row["overall_paper"]


@pytest.mark.slow
def test_table4_evaluation_reuses_the_training_checkpoint(tmp_path: Path) -> None:
    """A training row and one of its evaluation rows in one sweep: the evaluation loads last.ckpt."""
    sweep_dir = tmp_path / "table4"
    result = run_app(
        [
            "-m",
            "table=table4",
            "experiment=table4_train_40x32,table4_eval_40x32_50x37",
            "debug=smoke",
            f"hydra.sweep.dir={sweep_dir}",
        ],
    )
    assert_ok(result, sweep_dir)
    assert [job.name for job in job_dirs(sweep_dir)] == [
        "table4_eval_40x32_50x37_seed42",
        "table4_train_40x32_seed42",
    ]
    evaluation = json.loads((sweep_dir / "table4_eval_40x32_50x37_seed42" / "metrics.json").read_text())
    assert evaluation["test_num_levels"] == 6
    assert evaluation["test_seconds_per_view"] > 0
    assert not (sweep_dir / "table4_eval_40x32_50x37_seed42" / "checkpoints").exists(), "evaluation trained"
    rows = {row["experiment"]: row for row in run_collector(sweep_dir, "table4")}
    assert rows["table4_eval_40x32_50x37"]["status"] == "ok"
    assert float(rows["table4_eval_40x32_50x37"]["mem_mb_mean"]) > 0
    assert rows["table4_eval_20x16_50x37"]["status"] == "missing"
