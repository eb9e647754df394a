"""Every ``python -m mscvp_lit ...`` command in README.md and experiments/README.md composes, and its
values have the types their components take: a documented command with a misspelt key or option, or
a value of the wrong type, fails here instead of for the reader. (Running them needs the data sets;
the main job and ``debug=smoke`` runs are covered by test_app_run.py and test_sweeps.py.)"""

from __future__ import annotations

import re
import shlex
from collections.abc import Iterator
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from helpers import REPO
from mscvp_lit.config.compose import config_dir
from mscvp_lit.config.types import type_problems

DOCS = (REPO / "README.md", REPO / "experiments" / "README.md")
APP = re.compile(r"(?:\.venv/bin/)?python -m mscvp_lit(?=\s|$)")
FLAGS = {"--cfg", "job", "hydra", "all", "--resolve", "-m", "--multirun", "..."}


def _variables(text: str) -> dict[str, str]:
    """Shell variables the document defines on lines of their own (``DTU="data.root=..."``)."""
    found = {}
    for name, value in re.findall(r"^([A-Z][A-Z0-9_]*)=(.+)$", text, re.M):
        parts = shlex.split(value)
        found[name] = parts[0] if parts else ""
    return found


def _code_lines(text: str) -> Iterator[str]:
    """Lines of the bash blocks (continuations joined, comments dropped) and inline code spans."""
    for block in re.findall(r"```bash\n(.*?)```", text, re.S):
        joined = re.sub(r"\\\n\s*", " ", block)
        for line in joined.splitlines():
            yield line.split(" #", 1)[0].strip()
    yield from re.findall(r"`([^`\n]*python -m mscvp_lit[^`\n]*)`", text)


def _shell_words(rest: str, variables: dict[str, str]) -> list[str]:
    """The words bash makes of ``rest``: an unquoted ``$NAME`` is split at whitespace, quotes and all."""
    words = []
    for word in shlex.split(rest):
        if word.startswith("$") and word[1:] in variables:
            words.extend(variables[word[1:]].split())
        else:
            words.append(word)
    return words


def app_lines() -> Iterator[tuple[str, str, dict[str, str]]]:
    """``(where, what follows python -m mscvp_lit, the document's shell variables)`` of every app
    command line of the documents; placeholders to fill in (``<row>``, ``<run dir>``) left out."""
    for doc in DOCS:
        text = doc.read_text()
        variables = _variables(text)
        for line in _code_lines(text):
            match = APP.search(line)
            if match is not None and "<" not in line:
                yield f"{doc.relative_to(REPO)}: {line.strip()}", line[match.end() :], variables


def documented_commands() -> list[tuple[str, list[str]]]:
    """``(the command as written, its overrides)``: sweeps reduced to their first job."""
    commands = []
    for where, rest, variables in app_lines():
        if APP.search(rest):
            continue
        words = _shell_words(rest, variables)
        args = [a for a in words if a not in FLAGS and not a.startswith("glob(")]
        overrides = [_first_job(a) for a in args if "=" in a]
        commands.append((where, overrides))
    return commands


def _with_sweep_params(overrides: list[str]) -> list[str]:
    """A table's sweep adds its row parameters (``experiment=...``): the first job gets the first."""
    table = next((o.split("=", 1)[1] for o in overrides if o.startswith("table=")), None)
    if table is None:
        return overrides
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        params = compose("main", overrides=[f"table={table}"], return_hydra_config=True).hydra.sweeper.params
    given = {o.split("=", 1)[0] for o in overrides}
    GlobalHydra.instance().clear()
    return [*(_first_job(f"{k}={v}") for k, v in (params or {}).items() if k not in given), *overrides]


def _first_job(override: str) -> str:
    """``seed=1,2,3`` -> ``seed=1`` (a sweep's first job); lists and quoted values stay."""
    key, value = override.split("=", 1)
    if "," in value and not value.startswith(("[", "{", "'", '"')):
        value = value.split(",", 1)[0]
    return f"{key}={value}"


COMMANDS = documented_commands()


@pytest.fixture(autouse=True)
def _fresh_hydra() -> Iterator[None]:
    GlobalHydra.instance().clear()
    yield
    GlobalHydra.instance().clear()


def test_the_documents_have_commands() -> None:
    assert len(COMMANDS) >= 30
    assert any("table=table3" in " ".join(o) for _, o in COMMANDS)
    # the shell variables of experiments/README.md are substituted
    assert any("data.train_root=/data/dtu/dtu-train-128" in o for _, ov in COMMANDS for o in ov)


@pytest.mark.parametrize(("command", "overrides"), COMMANDS, ids=[c for c, _ in COMMANDS])
def test_documented_command_composes(command: str, overrides: list[str], tmp_path: Path) -> None:
    overrides = _with_sweep_params(overrides)
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose("main", overrides=overrides, return_hydra_config=True)
    assert type_problems(cfg, ("data", "model", "trainer", "callbacks", "logger")) == [], command
