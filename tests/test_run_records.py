"""A refused or repeated run never loses or mixes a run's record: a refusal writes nothing into the
earlier run's dir (its ``.hydra/`` stays byte-identical), ``overwrite=true`` moves the earlier results
aside into ``.previous-<time>/``, a run that stops at start-up leaves no run dir behind, and a run that
stops later records its error in its own log file."""

from __future__ import annotations

import hashlib
import logging
import shutil
from pathlib import Path

import pytest

from helpers import compose_app, run_cli


def tree_digest(folder: Path) -> dict[str, str]:
    """Every file under ``folder`` (relative path) with the SHA-256 of its bytes."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def test_a_refused_run_leaves_the_earlier_run_byte_identical(
    finished_smoke_run: Path, tmp_path: Path
) -> None:
    run_dir = tmp_path / "copy"
    shutil.copytree(finished_smoke_run, run_dir)
    before = tree_digest(run_dir)
    assert ".hydra/overrides.yaml" in before and ".hydra/config.yaml" in before
    result = run_cli("debug=smoke", "logger=csv", "seed=3", f"hydra.run.dir={run_dir}")
    assert result.returncode == 2, (result.stdout + result.stderr)[-3000:]
    assert "already holds results" in result.stderr
    assert tree_digest(run_dir) == before


def test_overwrite_moves_the_earlier_results_aside(finished_smoke_run: Path, tmp_path: Path) -> None:
    run_dir = tmp_path / "copy"
    shutil.copytree(finished_smoke_run, run_dir)
    before = tree_digest(run_dir)
    assert any(name.startswith("depth/") for name in before)
    result = run_cli(
        "debug=smoke", "logger=csv", "test=false", "trainer.limit_train_batches=1", "overwrite=true",
        f"hydra.run.dir={run_dir}",
    )  # fmt: skip
    assert result.returncode == 0, (result.stdout + result.stderr)[-3000:]
    moved = [p for p in run_dir.iterdir() if p.name.startswith(".previous-")]
    assert len(moved) == 1, sorted(p.name for p in run_dir.iterdir())
    assert f"the earlier results of {run_dir} were moved to {moved[0]}" in result.stdout
    assert tree_digest(moved[0]) == before
    # nothing of the earlier run beside the new one: a run with test=false writes no depth maps
    left = sorted(p.name for p in run_dir.iterdir())
    assert not {"depth", "points", "previews", "confidence"} & set(left), left
    assert (run_dir / ".hydra" / "overrides.yaml").read_text().count("overwrite=true") == 1


def test_a_run_that_stops_at_start_up_leaves_no_run_dir(tmp_path: Path) -> None:
    run_dir = tmp_path / "new"
    result = run_cli("debug=smoke", "logger=csv", "data.num_train_scenes=-1", f"hydra.run.dir={run_dir}")
    assert result.returncode == 2, (result.stdout + result.stderr)[-3000:]
    assert "every split needs at least one scene" in result.stderr
    assert not run_dir.exists(), sorted(p.name for p in run_dir.rglob("*"))


def test_a_run_that_stops_later_records_the_error_in_its_log(tmp_path: Path) -> None:
    from mscvp_lit.app.record import Progress, write_failure

    cfg = compose_app(["debug=smoke"], tmp_path)
    log_file = tmp_path / "mscvp_lit.log"
    handler = logging.FileHandler(log_file, delay=True)
    handler.setFormatter(logging.Formatter("[%(levelname)s] %(message)s"))  # as Hydra's job log
    root = logging.getLogger()
    root.addHandler(handler)
    try:
        write_failure(cfg, ValueError("data file x.pfm is corrupt"), Progress(committed=True))
    finally:
        root.removeHandler(handler)
        handler.close()
    assert log_file.read_text() == "[ERROR] the run stopped: ValueError: data file x.pfm is corrupt\n"
    assert '"status": "failed"' in (tmp_path / "metrics.json").read_text()


@pytest.mark.parametrize("committed", [False, True])
def test_the_failure_record_of_a_single_run_needs_a_started_run(tmp_path: Path, committed: bool) -> None:
    from mscvp_lit.app.record import Progress, write_failure

    cfg = compose_app(["debug=smoke"], tmp_path)
    write_failure(cfg, ValueError("bad"), Progress(committed=committed))
    assert (tmp_path / "metrics.json").is_file() == committed
