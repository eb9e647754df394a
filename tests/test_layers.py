"""The package's layers: the file formats and the errors import no torch or configuration library, and
only the data package reads them through ``data/io.py``."""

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
    # the checker below must see `from .io import ...` inside data/ as mscvp_lit.data.io
    assert "mscvp_lit.data.io" in imported_modules(PACKAGE / "data" / "base.py")
    assert "mscvp_lit.data.io" in imported_modules(PACKAGE / "data" / "synthetic" / "generate.py")


def test_only_the_data_package_imports_data_io() -> None:
    outside = [p for p in sorted(PACKAGE.rglob("*.py")) if not p.is_relative_to(PACKAGE / "data")]
    for folder in ("tests", "bench", "scripts", "experiments"):
        outside += sorted((REPO / folder).rglob("*.py"))
    outside.remove(Path(__file__).resolve())  # the re-export test below imports it on purpose
    assert len(outside) > 50
    importers = [str(p.relative_to(REPO)) for p in outside if "mscvp_lit.data.io" in imported_modules(p)]
    assert importers == [], "import mscvp_lit.formats / mscvp_lit.errors instead"


def test_data_io_still_offers_what_the_data_modules_import() -> None:
    import mscvp_lit.data.io as data_io
    import mscvp_lit.errors
    import mscvp_lit.formats

    names = {"DataFormatError", "DEFAULT_DATA_HINT", *mscvp_lit.formats.__all__}
    assert {"read_pfm", "write_scan_list", "pair_line_numbers", "DTU_NUM_DEPTH_PLANES"} <= names
    for name in sorted(names):
        source = mscvp_lit.errors if hasattr(mscvp_lit.errors, name) else mscvp_lit.formats
        assert getattr(data_io, name) is getattr(source, name), name
