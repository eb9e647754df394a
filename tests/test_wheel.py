"""The documented ``python -m mscvp_lit...`` commands work from an installed wheel, outside the checkout."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import zipfile
from dataclasses import dataclass
from pathlib import Path

import pytest

from helpers import SUBPROCESS_TIMEOUT_S

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


@dataclass(frozen=True)
class Installed:
    wheel: Path
    python: Path
    venv: Path
    cwd: Path  # a directory outside the checkout


def run(
    installed: Installed, *args: str, timeout: float = SUBPROCESS_TIMEOUT_S
) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MSCVP_PAPER_TABLES")}
    env["WANDB_MODE"] = "offline"
    return subprocess.run(
        [str(installed.python), *args],
        cwd=installed.cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Installed:
    pytest.importorskip(
        "hatchling", reason="the wheel is built without build isolation: pip install -e .[dev]"
    )
    root = tmp_path_factory.mktemp("wheel")
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run(
        [*pip, "wheel", "--no-deps", "--no-build-isolation", "-w", str(root), str(REPO)], check=True
    )
    (wheel,) = root.glob("mscvp_lit-*.whl")
    venv = root / "venv"
    subprocess.run(
        [sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", str(venv)], check=True
    )
    python = venv / "bin" / "python"
    subprocess.run(
        [*pip, "--python", str(python), "install", "--no-deps", "--no-index", str(wheel)], check=True
    )
    # torch & co. from this interpreter's site-packages (the venv's "system" ones are the base
    # interpreter's); a .pth path entry is not itself scanned for .pth files, so the editable
    # install there stays inactive
    site = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    (Path(site) / "_deps_from_dev_venv.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    cwd = root / "cwd"
    cwd.mkdir()
    return Installed(wheel=wheel, python=python, venv=venv, cwd=cwd)


def test_wheel_ships_conf_paper_tables_and_weights_but_not_the_benchmarks(installed: Installed) -> None:
    names = zipfile.ZipFile(installed.wheel).namelist()
    assert "mscvp_lit/conf/main.yaml" in names
    assert {f"mscvp_lit/tables/paper_tables/table{i}.csv" for i in range(1, 5)} <= set(names)
    assert {"mscvp_lit/weights/real_frames.ckpt", "mscvp_lit/weights/real_frames.json"} <= set(names)
    assert not [n for n in names if n.startswith(("mscvp_lit/bench/", "bench/"))]


def test_the_wheel_not_the_checkout_is_imported(installed: Installed) -> None:
    completed = run(installed, "-c", "import mscvp_lit; print(mscvp_lit.__file__)")
    assert completed.returncode == 0, completed.stderr
    module = Path(completed.stdout.strip()).resolve()
    assert module.is_relative_to(installed.venv.resolve()), module
    assert run(installed, "-c", "import bench").returncode != 0


@pytest.mark.parametrize(
    "command",
    [
        ["mscvp_lit", "--help"],
        ["mscvp_lit.tables", "--help"],
        ["mscvp_lit.export", "--help"],
        ["mscvp_lit.compat", "--help"],
        ["mscvp_lit.evaluation.dtu", "--help"],
        ["mscvp_lit.data.synthetic", "--help"],
    ],
    ids=lambda c: c[0],
)
def test_documented_command_help(installed: Installed, command: list[str]) -> None:
    completed = run(installed, "-m", *command)
    assert completed.returncode == 0, completed.stderr[-4000:]
    assert completed.stdout.strip()


def test_app_config_composes_from_the_packaged_conf(installed: Installed) -> None:
    completed = run(installed, "-m", "mscvp_lit", "--cfg", "job")
    assert completed.returncode == 0, completed.stderr[-4000:]
    assert "model:" in completed.stdout and "trainer:" in completed.stdout
    assert not (installed.cwd / "outputs").exists()


def test_tables_collect_reads_the_packaged_paper_tables(installed: Installed) -> None:
    sweep = installed.cwd / "sweep"
    job = sweep / "0_main_dtu_seed42"
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "config.yaml").write_text("experiment_name: main_dtu\nseed: 42\n")
    (job / ".hydra" / "overrides.yaml").write_text("- experiment=main_dtu\n- seed=42\n")
    metrics = {"test/acc": 0.4, "test/comp": 0.3, "test/overall": 0.35, "test/mae": 1.0}
    payload = {
        "experiment": "main_dtu",
        "seed": 42,
        "status": "ok",
        "error": None,
        "metrics": metrics,
        "wall_time_s": 1.0,
        "peak_memory_bytes": 0,
        "peak_memory_kind": "cuda",
        "test_seconds_per_view": None,
        "test_num_levels": 6,
        "config_overrides": [],
    }
    (job / "metrics.json").write_text(json.dumps(payload))
    completed = run(installed, "-m", "mscvp_lit.tables", "collect", str(sweep), "--table", "table1")
    assert completed.returncode == 0, completed.stderr[-4000:]
    assert completed.stdout.startswith("### Table 1")
    assert "0.328" in completed.stdout  # the published "Ours" overall
    assert (sweep / "table1.csv").is_file()
