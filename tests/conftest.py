"""Shared fixtures."""

from __future__ import annotations

from pathlib import Path

import pytest

import mscvp_lit  # noqa: F401  registers the config schema that conf/main.yaml starts from
from helpers import SHARED


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """``../shared`` beside the checkout; tests that need it skip when it is absent."""
    if not SHARED.is_dir():
        pytest.skip(f"{SHARED} not present")
    return SHARED


@pytest.fixture(scope="session")
def finished_smoke_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One finished ``debug=smoke`` run dir (trained, tested, fused), shared by the tests that only need
    a finished run: copy it (``shutil.copytree``) before changing anything in it."""
    from helpers import run_cli

    run_dir = tmp_path_factory.mktemp("finished") / "run"
    result = run_cli("debug=smoke", "logger=csv", f"hydra.run.dir={run_dir}")
    assert result.returncode == 0, (result.stdout + result.stderr)[-3000:]
    return run_dir
