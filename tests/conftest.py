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
