"""Bad overrides stop the app with a non-zero exit and one readable message, not a traceback."""

from __future__ import annotations

from pathlib import Path

import pytest

from helpers import SUBPROCESS_TIMEOUT_S, run_cli


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        (["data=dtu", "data.root=/nonexistent/dtu"], "data.root=/nonexistent/dtu does not exist"),
        (["model.optimizer.lr=-0.001"], "model.optimizer.lr=-0.001 must be a positive number"),
        (["model/net/cost_volume=no_such_volume"], "no_such_volume"),
        (["model.net.num_levels=0"], "model.net.num_levels=0"),
        (["train=false", "test=false"], "nothing to do"),
        (["ckpt_path=/nonexistent/last.ckpt"], "ckpt_path=/nonexistent/last.ckpt is not a file"),
    ],
)
def test_bad_override_exits_with_readable_error(tmp_path: Path, overrides: list[str], expected: str) -> None:
    result = run_cli(*overrides, f"hydra.run.dir={tmp_path}", "logger=csv")
    assert result.returncode != 0
    message = result.stderr + result.stdout
    assert expected in message, message[-2000:]
    assert "Traceback" not in message, message[-3000:]


def test_unknown_target_names_the_component(tmp_path: Path) -> None:
    result = run_cli(
        "model.net.cost_volume._target_=mscvp_lit.no_such.Module",
        f"hydra.run.dir={tmp_path}",
        "logger=csv",
    )
    assert result.returncode != 0
    message = result.stderr + result.stdout
    assert "model" in message and "mscvp_lit.no_such.Module" in message, message[-2000:]
    assert "Traceback" not in message
    failed = (tmp_path / "metrics.json").read_text()
    assert '"status": "failed"' in failed


def test_unwritable_run_dir_is_one_line(tmp_path: Path) -> None:
    """Hydra creates the run dir before the app runs: its OSError, too, is one line with the fix."""
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    result = run_cli("debug=smoke", f"hydra.run.dir={blocker}/run", timeout=SUBPROCESS_TIMEOUT_S)
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr[-3000:]
    assert lines[0].startswith(f"mscvp_lit: error: cannot use {blocker}") and "hydra.run.dir=DIR" in lines[0]


def test_nested_key_typo_suggests_the_key_not_a_plus(tmp_path: Path) -> None:
    result = run_cli("trainer.max_epoch=3", f"hydra.run.dir={tmp_path}", timeout=SUBPROCESS_TIMEOUT_S)
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert lines == [
        "mscvp_lit: error: trainer.max_epoch=3: trainer has no key 'max_epoch'; did you mean trainer.max_epochs=3?"
    ], result.stderr[-3000:]
