"""Bad overrides stop the app with a non-zero exit and one readable message, not a traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from helpers import REPO, SUBPROCESS_TIMEOUT_S, cli_env, run_cli


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        (["data=dtu", "data.root=/nonexistent/dtu"], "data.root=/nonexistent/dtu does not exist"),
        (["model.optimizer.lr=-0.001"], "model.optimizer.lr=-0.001 must be a positive number"),
        (["model/net/cost_volume=no_such_volume"], "no_such_volume"),
        (["model.net.num_levels=0"], "model.net.num_levels=0"),
        (["train=false", "test=false"], "nothing to do"),
        (["ckpt_path=/nonexistent/last.ckpt"], "ckpt_path=/nonexistent/last.ckpt is not a file"),
        (
            ["data.test_views=1"],
            "data.test_views=1 is too few: a sample is a reference view and at least one",
        ),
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
    # stopped at start-up: nothing written into the run dir (which was there before, so it stays)
    assert tmp_path.is_dir() and list(tmp_path.iterdir()) == []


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


@pytest.mark.parametrize(
    ("override", "suggested"),
    [
        # a node holding an interpolation that needs the Hydra runtime (output_dir): not resolved
        ("callbacks.test_export.write_previews=false", "callbacks.test_export.view_files.previews=false"),
        ("callbacks.test_export.dtu_thin=0.5", "callbacks.test_export.evaluator.dtu_thin=0.5"),
    ],
)
def test_a_key_one_level_down_is_suggested(tmp_path: Path, override: str, suggested: str) -> None:
    result = run_cli("debug=smoke", override, f"hydra.run.dir={tmp_path / 'run'}")
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].endswith(f"did you mean {suggested}?"), result.stderr[-3000:]
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    ("argument", "expected"),
    [
        ("--data=blendedmvs", "--data=blendedmvs: overrides take no leading dashes: data=blendedmvs"),
        ("data.root=~/scenes", "use data.root=$HOME/scenes or an absolute path"),
        ("test_views=4", "did you mean data.test_views=4?"),
        ("max_epochs=3", "did you mean trainer.max_epochs=3?"),
    ],
)
def test_a_misread_override_names_the_form_to_use(tmp_path: Path, argument: str, expected: str) -> None:
    result = run_cli(argument, f"hydra.run.dir={tmp_path / 'run'}")
    assert result.returncode == 2
    assert expected in result.stderr and "Traceback" not in result.stderr, result.stderr[-2000:]
    assert not (tmp_path / "run").exists()


def test_one_row_of_a_table_runs_without_m() -> None:
    from mscvp_lit.app.run_guards import check_run_mode
    from mscvp_lit.errors import ConfigError

    check_run_mode("table2", False, ["table=table2", "experiment=strategy_dhs1", "debug=smoke"])
    with pytest.raises(ConfigError, match="needs -m"):
        check_run_mode("table2", False, ["table=table2", "debug=smoke"])
    with pytest.raises(ConfigError, match="needs -m"):
        check_run_mode("table2", False, ["table=table2", "experiment=strategy_dhs1,strategy_dhs1_dhs2"])


def test_an_unknown_key_is_answered_before_torch_is_imported(tmp_path: Path) -> None:
    """A typo is refused by the config alone: neither torch nor Lightning is imported for it (they take most
    of a refused command's time), and nothing is written."""
    probe = (
        "import runpy, sys\n"
        f"sys.argv = ['mscvp_lit', 'model.optimizr.lr=1', 'hydra.run.dir={tmp_path / 'run'}']\n"
        "try:\n"
        "    runpy.run_module('mscvp_lit', run_name='__main__', alter_sys=True)\n"
        "except SystemExit as stop:\n"
        "    print('exit', stop.code)\n"
        "print('imported', sorted(m for m in ('torch', 'lightning') if m in sys.modules))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", probe], cwd=REPO, env=cli_env(), capture_output=True, text=True,
        timeout=SUBPROCESS_TIMEOUT_S, check=False,
    )  # fmt: skip
    assert "did you mean model.optimizer.lr=1?" in result.stderr
    assert result.stdout.splitlines()[-2:] == ["exit 2", "imported []"]
    assert not (tmp_path / "run").exists()
