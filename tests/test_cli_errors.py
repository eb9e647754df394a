"""Bad overrides stop the app with a non-zero exit and one readable message, not a traceback."""

from __future__ import annotations

from pathlib import Path

import pytest

from helpers import run_cli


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
