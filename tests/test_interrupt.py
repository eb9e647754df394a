"""Ctrl-C and SIGTERM during training: said at once (before the running operation returns), then one
line with the checkpoint written and the exact resume command, and that command, pasted as printed,
resumes into the same run dir (a sweep job's into its own job dir) keeping the earlier CSV history."""

from __future__ import annotations

import json
import shlex
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import REPO, SUBPROCESS_TIMEOUT_S, cli_env


def test_ctrl_c_prints_the_resume_command_which_keeps_the_history(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    args = [
        "debug=smoke",
        "logger=csv",
        "test=false",
        "trainer.limit_train_batches=100",
        "trainer.log_every_n_steps=1",
        "callbacks.progress.every_n_steps=1",
    ]
    process = subprocess.Popen(
        [sys.executable, "-m", "mscvp_lit", *args, f"hydra.run.dir={run_dir}"],
        cwd=REPO,
        env=cli_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a shell's background job starts with SIGINT ignored, which Python then keeps: restore it
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    assert process.stdout is not None
    seen = []
    for line in process.stdout:  # plain progress lines: stdout is a pipe, not a terminal
        seen.append(line)
        if line.startswith("epoch 0 step 3/"):
            process.send_signal(signal.SIGINT)
            break
    rest, err = process.communicate(timeout=SUBPROCESS_TIMEOUT_S)
    assert process.returncode == 130, "".join(seen) + rest + err[-3000:]
    lines = [line for line in err.splitlines() if line.startswith("mscvp_lit:")]
    saved = run_dir / "checkpoints" / "on_exception.ckpt"
    assert len(lines) == 2 and "Traceback" not in err, err[-3000:]
    assert lines[0].startswith("mscvp_lit: Ctrl-C (train, step ") and "Ctrl-C again stops at once" in lines[0]
    lines = lines[1:]
    assert (
        lines[0].startswith("mscvp_lit: interrupted at step") and f"checkpoint written: {saved}" in lines[0]
    )
    assert saved.is_file() and (run_dir / "csv" / "metrics.csv").is_file()
    command = shlex.split(lines[0].split("resume with: ", 1)[1])
    assert command[:3] == ["python", "-m", "mscvp_lit"]
    assert command[-2:] == [f"ckpt_path={saved}", f"hydra.run.dir={run_dir}"]
    earlier = (run_dir / "csv" / "metrics.csv").read_text()
    resumed = subprocess.run(
        [sys.executable, *command[1:], "trainer.limit_train_batches=4"],
        cwd=REPO,
        env={**cli_env(), "PYTHONWARNINGS": "default"},  # the warnings a user sees
        capture_output=True,
        text=True,
        timeout=SUBPROCESS_TIMEOUT_S,
        check=False,
    )
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    # the history is kept, so Lightning's "Previous log files ... will be deleted" would mislead
    assert "Previous log files" not in resumed.stderr, resumed.stderr[-3000:]
    assert (run_dir / "csv" / "metrics.1.csv").read_text() == earlier
    assert (run_dir / "csv" / "metrics.csv").is_file()


def test_sigterm_in_a_sweep_job_is_named_and_its_printed_command_resumes_that_job(tmp_path: Path) -> None:
    sweep = tmp_path / "sweep"
    args = [
        "-m", "table=table2", "debug=smoke", "test=false", "trainer.limit_train_batches=100",
        "callbacks.progress.every_n_steps=1", f"hydra.sweep.dir={sweep}",
    ]  # fmt: skip
    process = subprocess.Popen(
        [sys.executable, "-m", "mscvp_lit", *args],
        cwd=REPO,
        env=cli_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert process.stdout is not None
    for line in process.stdout:
        if line.startswith("epoch 0 step 3/"):
            process.send_signal(signal.SIGTERM)
            break
    rest, err = process.communicate(timeout=SUBPROCESS_TIMEOUT_S)
    assert process.returncode == 143, rest + err[-3000:]
    job_dir = next(p for p in sweep.iterdir() if p.name.startswith("0_"))
    lines = [line for line in err.splitlines() if line.startswith("mscvp_lit:")]
    assert lines[0].startswith("mscvp_lit: SIGTERM (a time limit or pre-emption) (train, step "), err[-3000:]
    assert lines[-1].startswith("mscvp_lit: terminated at step"), err[-3000:]
    record = json.loads((job_dir / "metrics.json").read_text())
    assert record["status"] == "failed" and record["error"] == "KeyboardInterrupt: terminated (SIGTERM)"
    command = shlex.split(lines[-1].split("resume with: ", 1)[1])
    assert command[:3] == ["python", "-m", "mscvp_lit"] and "-m" not in command[3:]
    assert f"hydra.run.dir={job_dir}" in command
    resumed = subprocess.run(
        [sys.executable, *command[1:], "trainer.limit_train_batches=4"],
        cwd=REPO,
        env=cli_env(),
        capture_output=True,
        text=True,
        timeout=SUBPROCESS_TIMEOUT_S,
        check=False,
    )
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert json.loads((job_dir / "metrics.json").read_text())["status"] == "ok"
    assert sorted(p.name for p in sweep.iterdir() if p.is_dir()) == [job_dir.name]


WATCHED_SCRIPT = """
import sys, time, torch
from mscvp_lit.app.interrupts import InterruptWatch
torch.set_num_threads(1)
InterruptWatch(stream=sys.stdout).install()
a = torch.randn(2000, 2000)
print("ready", flush=True)
try:
    for _ in range(100):
        torch.linalg.matrix_power(a, 2**16)  # one long C++ call (16 products)
        print("operation returned", flush=True)
except KeyboardInterrupt as err:
    print(f"KeyboardInterrupt {err}", flush=True)
"""


@pytest.mark.parametrize("presses", [1, 2])
def test_ctrl_c_is_answered_before_the_running_operation_returns(tmp_path: Path, presses: int) -> None:
    script = tmp_path / "watched.py"
    script.write_text(WATCHED_SCRIPT)
    process = subprocess.Popen(
        [sys.executable, str(script)],
        cwd=REPO,
        env=cli_env(),
        stdout=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    assert process.stdout is not None
    seen = []
    for line in process.stdout:
        seen.append(line.strip())
        if line.startswith("operation returned") and len(seen) == 2:
            process.send_signal(signal.SIGINT)  # just after one call returned: the next one is running
        if line.startswith("mscvp_lit: Ctrl-C"):
            if presses == 2:
                process.send_signal(signal.SIGINT)
            break
    rest, _ = process.communicate(timeout=SUBPROCESS_TIMEOUT_S)
    lines = [*seen, *rest.splitlines()]
    told = next(i for i, line in enumerate(lines) if line.startswith("mscvp_lit: Ctrl-C"))
    assert lines[told - 1] == "operation returned" and len(lines) > told + 1, lines
    if presses == 1:
        assert lines[told + 1] == "KeyboardInterrupt Ctrl-C", lines
        assert process.returncode == 0
    else:
        assert lines[told + 1] == "mscvp_lit: second Ctrl-C: stopping now, without a checkpoint", lines
        assert process.returncode == 130
