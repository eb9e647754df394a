"""Ctrl-C during training: one line with the checkpoint written and the exact resume command, and that
command resumes into the same run dir keeping the earlier CSV history. Two tiny runs (about a minute)."""

from __future__ import annotations

import shlex
import signal
import subprocess
import sys
from pathlib import Path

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
    assert len(lines) == 1 and "Traceback" not in err, err[-3000:]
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
        env=cli_env(),
        capture_output=True,
        text=True,
        timeout=SUBPROCESS_TIMEOUT_S,
        check=False,
    )
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert (run_dir / "csv" / "metrics.1.csv").read_text() == earlier
    assert (run_dir / "csv" / "metrics.csv").is_file()
