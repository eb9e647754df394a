"""The end-of-sweep report (a row per job: ok / failed with its error / not run), the exit status of a
sweep with a failed row, and ``sweep.skip_done=true`` rerunning only the rows that are not ok."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

from helpers import SUBPROCESS_TIMEOUT_S, run_cli
from mscvp_lit.app import sweep_report
from mscvp_lit.app.sweep_report import SweepReport, SweepRow, format_report, planned_jobs, sweep_rows
from mscvp_lit.config.compose import config_dir


@pytest.fixture(autouse=True)
def _fresh_hydra() -> Iterator[None]:
    GlobalHydra.instance().clear()
    yield
    GlobalHydra.instance().clear()


def _job(sweep: Path, name: str, overrides: list[str], record: dict[str, object] | None) -> Path:
    job = sweep / name
    (job / ".hydra").mkdir(parents=True)
    OmegaConf.save(OmegaConf.create(overrides), job / ".hydra" / "overrides.yaml")
    if record is not None:
        (job / "metrics.json").write_text(json.dumps(record))
    return job


def test_rows_follow_the_plan_with_their_status(tmp_path: Path) -> None:
    plan = [["experiment=a", "debug=smoke"], ["experiment=b", "debug=smoke"], ["experiment=c", "debug=smoke"]]
    _job(tmp_path, "0_a", plan[0], {"status": "ok"})
    # a rerun with sweep.skip_done=true is the same row
    _job(tmp_path, "1_b", [*plan[1], "sweep.skip_done=true"], {"status": "failed", "error": "E: one\ntwo"})
    _job(tmp_path, "9_other", ["experiment=z"], {"status": "ok"})
    rows = sweep_rows(tmp_path, plan)
    assert rows == [
        SweepRow("0_a", "ok"),
        SweepRow("1_b", "failed", "E: one"),
        SweepRow("experiment=c", "not run", "no job dir"),
    ]
    report = format_report(rows, tmp_path, ["-m", "experiment=a,b,c", "debug=smoke"])
    lines = report.splitlines()
    assert lines[1].split() == ["0_a", "ok"] and lines[2].split()[:3] == ["1_b", "failed", "E:"]
    assert "1 ok, 1 failed, 1 not run" in report
    assert lines[-1].endswith(
        f"python -m mscvp_lit -m experiment=a,b,c debug=smoke hydra.sweep.dir={tmp_path} sweep.skip_done=true"
    )


def test_a_job_dir_without_metrics_did_not_finish(tmp_path: Path) -> None:
    _job(tmp_path, "0", ["seed=1"], None)
    assert sweep_rows(tmp_path, None) == [
        SweepRow("0", "not run", "no metrics.json (stopped before it finished)")
    ]


def test_the_plan_of_a_table_sweep(tmp_path: Path) -> None:
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose("main", overrides=["table=table3"], return_hydra_config=True)
    OmegaConf.set_readonly(cfg.hydra, False)
    cfg.hydra.overrides.task = ["table=table3", "seed=1,2"]  # what -m table=table3 seed=1,2 records
    jobs = planned_jobs(cfg)
    assert jobs is not None and len(jobs) == 12
    assert jobs[0] == ["experiment=ablation_cvp", "table=table3", "seed=1"]


def test_the_callback_records_a_failed_sweep(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _job(tmp_path, "0", ["seed=1"], {"status": "failed", "error": "ConfigError: bad"})
    config = OmegaConf.create({"hydra": {"sweep": {"dir": str(tmp_path)}}})
    callback = SweepReport()
    callback.on_multirun_start(config)  # no sweeper: the rows are the job dirs found
    callback.on_multirun_end(config)
    assert sweep_report.last_sweep_failed()
    assert "0  failed  ConfigError: bad" in capsys.readouterr().out
    (tmp_path / "0" / "metrics.json").write_text(json.dumps({"status": "ok"}))
    callback.on_multirun_end(config)
    assert not sweep_report.last_sweep_failed()


def test_a_sweep_with_a_failed_row_reports_it_exits_1_and_reruns_only_that_row(tmp_path: Path) -> None:
    """Row 0 tests the untrained network (a few seconds), row 1 fails its config check at start-up."""
    sweep = tmp_path / "sweep"
    args = ["-m", "debug=smoke", "train=false", "logger=csv", "model.optimizer.lr=0.001,-1"]
    first = run_cli(*args, f"hydra.sweep.dir={sweep}", timeout=SUBPROCESS_TIMEOUT_S)
    out = first.stdout + first.stderr
    assert first.returncode == 1, out[-3000:]
    assert "1 ok, 1 failed, 0 not run" in first.stdout, out[-3000:]
    assert "failed  ConfigError: invalid configuration: model.optimizer.lr=-1 must be" in first.stdout
    assert "sweep.skip_done=true" in first.stdout.splitlines()[-1]
    done = sweep / "0" / "metrics.json"
    before = done.read_text()
    second = run_cli(*args, f"hydra.sweep.dir={sweep}", "sweep.skip_done=true", timeout=SUBPROCESS_TIMEOUT_S)
    assert second.returncode == 1, (second.stdout + second.stderr)[-3000:]
    assert f"{sweep / '0'} is done (metrics.json: ok): skipped" in second.stdout
    assert done.read_text() == before
    assert json.loads((sweep / "1" / "metrics.json").read_text())["status"] == "failed"
