"""Shared fixtures."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import torch

import mscvp_lit  # noqa: F401  registers the config schema that conf/main.yaml starts from
from helpers import SHARED


def _share_the_cores_between_workers() -> None:
    """Under pytest-xdist (``make test`` runs ``-n auto``) the workers share the machine's cores: each
    worker's torch, and every app process it starts (through the environment), gets cores // workers
    threads, so that the workers do not oversubscribe the cores (two 2-thread trainings on 2 cores run
    several times slower than one after the other)."""
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    if workers <= 1:
        return
    threads = max(1, (os.cpu_count() or 1) // workers)
    for variable in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(variable, str(threads))
    torch.set_num_threads(int(os.environ["OMP_NUM_THREADS"]))


_share_the_cores_between_workers()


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
    from helpers import SMALL_SMOKE, run_cli

    run_dir = tmp_path_factory.mktemp("finished") / "run"
    result = run_cli(*SMALL_SMOKE, "logger=csv", f"hydra.run.dir={run_dir}")
    assert result.returncode == 0, (result.stdout + result.stderr)[-3000:]
    return run_dir


# the modules whose tests run longest (app runs, sweeps): collected first, so that the workers start on
# them and the short tests fill the gaps, instead of one worker finishing a long sweep at the end alone
LONG_MODULES = ("test_sweeps.py", "test_interrupt.py", "test_app_run.py", "test_run_records.py")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    order = {name: rank for rank, name in enumerate(LONG_MODULES)}
    items.sort(key=lambda item: order.get(item.path.name, len(order)))
