"""The package's layers: the file formats and the errors import no torch or configuration library, and
every module imports them from where they are defined."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import REPO, SUBPROCESS_TIMEOUT_S, cli_env

PACKAGE = REPO / "src" / "mscvp_lit"
HEAVY = ("torch", "lightning", "omegaconf", "hydra")


def imported_modules(path: Path) -> set[str]:
    """The absolute names of the modules (and imported names) of a file; relative imports are resolved
    inside the package."""
    package = list(path.relative_to(PACKAGE.parent).parts[:-1]) if path.is_relative_to(PACKAGE) else []
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            module = ".".join([*base, *([node.module] if node.module else [])])
            found.add(module)
            found.update(f"{module}.{alias.name}" for alias in node.names)
    return found


@pytest.mark.parametrize("module", ["mscvp_lit.formats", "mscvp_lit.errors"])
def test_bottom_layer_loads_no_torch_or_config(module: str) -> None:
    # the top-level package registers the config schema (omegaconf, hydra): count what ``module`` adds
    code = (
        "import json, sys, mscvp_lit; before = set(sys.modules); "
        f"import {module}; print(json.dumps(sorted(set(sys.modules) - before)))"
    )
    completed = subprocess.run(
        [sys.executable, "-c", code],
        cwd=REPO,
        env=cli_env(),
        capture_output=True,
        text=True,
        check=True,
        timeout=SUBPROCESS_TIMEOUT_S,
    )
    added = json.loads(completed.stdout)
    assert module in added
    heavy = [m for m in added if m.split(".")[0] in HEAVY or m.startswith("mscvp_lit.data")]
    assert heavy == [], f"import {module} loads {heavy[:10]}"


def test_bottom_layer_files_import_no_torch_or_config() -> None:
    files = [PACKAGE / "errors.py", *sorted((PACKAGE / "formats").glob("*.py"))]
    assert len(files) >= 8
    for path in files:
        heavy = sorted(m for m in imported_modules(path) if m.split(".")[0] in HEAVY)
        assert heavy == [], f"{path.relative_to(REPO)} imports {heavy}"
        layers = sorted(
            m
            for m in imported_modules(path)
            if m.startswith("mscvp_lit.") and m.split(".")[1] not in ("errors", "formats")
        )
        assert layers == [], f"{path.relative_to(REPO)} imports {layers} from above the formats layer"


def test_imported_modules_resolves_relative_imports() -> None:
    # the checker below must see `from ..base import ...` inside data/datasets/ as mscvp_lit.data.base
    assert "mscvp_lit.data.base" in imported_modules(PACKAGE / "data" / "datasets" / "dtu.py")
    assert "mscvp_lit.data.samples.DepthPolicy" in imported_modules(PACKAGE / "data" / "base.py")


ERRORS = ("DataFormatError", "CheckpointError", "ConfigError", "NonFiniteLossError", "DEFAULT_DATA_HINT")


def _project_files() -> list[Path]:
    files = sorted(PACKAGE.rglob("*.py"))
    for folder in ("tests", "bench", "scripts", "experiments"):
        files += sorted((REPO / folder).rglob("*.py"))
    return files


def test_errors_and_formats_are_imported_from_their_own_modules() -> None:
    """No module re-exports the bottom layer for others to import (``data/io.py`` is gone); an error is
    imported from ``mscvp_lit.errors``, not through the module that raises it."""
    assert not (PACKAGE / "data" / "io.py").exists()
    files = _project_files()
    assert len(files) > 100
    indirect = []
    for path in files:
        for name in imported_modules(path):
            module, _, last = name.rpartition(".")
            homes = ("mscvp_lit.errors", "mscvp_lit.data")  # the data package's public API keeps its error
            if last in ERRORS and module.startswith("mscvp_lit") and module not in homes:
                indirect.append(f"{path.relative_to(REPO)}: {name}")
    assert indirect == [], "import errors from mscvp_lit.errors"
