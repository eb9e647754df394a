"""Start-up refusals and run-dir bookkeeping that keep a run from silently doing the wrong thing or
losing earlier work: a ``table=`` sweep started without ``-m``, a run dir that already holds results
(refused before anything is written there; with ``overwrite=true`` the earlier results are moved aside
into ``.previous-<time>/``), the run's ``.hydra/`` record written by the app once the run has passed its
checks, and the CSV history of a training that is resumed into its own dir."""

from __future__ import annotations

import json
import logging
import shlex
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from mscvp_lit.errors import ConfigError

# what a run leaves in its dir that a new one would replace (besides metrics.json with status ok)
RESULT_FOLDERS = ("checkpoints", "points", "depth")
# where overwrite=true moves an earlier run's files (``.previous-<time>``), inside the run dir
PREVIOUS_PREFIX = ".previous-"
# the run's own record of how it was made; the app writes it (hydra.output_subdir is null) once the run
# has passed its start-up checks, so that a refused run leaves the earlier record as it was
RECORD_DIR = ".hydra"


class RunDirInUse(ConfigError):
    """The run dir holds an earlier run's results; nothing may be written there (no failure record)."""


def command_line(overrides: Sequence[str], *, multirun: bool = False) -> str:
    """``python -m mscvp_lit [-m] OVERRIDES`` with each override quoted for a shell."""
    head = ["python", "-m", "mscvp_lit", *(["-m"] if multirun else [])]
    return " ".join([*head, *(shlex.quote(o) for o in overrides)])


def check_run_mode(table: str | None, multirun: bool, overrides: Sequence[str]) -> None:
    """A ``table=`` config is a sweep of the table's rows: without ``-m`` Hydra would run one default
    job named after the table. Raise :class:`ConfigError` with the command to use. One row of it
    (``experiment=`` given too, as in the resume command of a sweep job) runs without ``-m``."""
    if table is None or multirun:
        return
    if any(o.split("=", 1)[0] == "experiment" and "," not in o for o in overrides):
        return
    raise ConfigError(
        f"table={table} is a sweep over the table's rows and needs -m (without it one default job runs "
        f"under the table's name): {command_line(overrides, multirun=True)}"
    )


def run_status(output_dir: Path) -> str | None:
    """The ``status`` of ``output_dir/metrics.json`` (``ok`` / ``failed``), None without a readable one."""
    try:
        record: Any = json.loads((output_dir / "metrics.json").read_text())
    except (OSError, ValueError):
        return None
    return str(record.get("status")) if isinstance(record, dict) else None


def existing_results(output_dir: Path) -> list[str]:
    """What an earlier run left in ``output_dir`` that a new one would overwrite."""
    found = []
    if run_status(output_dir) == "ok":
        found.append("metrics.json")
    for name in RESULT_FOLDERS:
        folder = output_dir / name
        if folder.is_dir() and any(folder.iterdir()):
            found.append(f"{name}/")
    return found


def _is_inside(path: Path, folder: Path) -> bool:
    path, folder = path.expanduser().resolve(), folder.expanduser().resolve()
    return folder in path.parents


def check_output_dir(output_dir: Path, *, overwrite: bool, ckpt_path: str | None, train: bool) -> None:
    """Refuse a run dir holding results unless ``overwrite``; a training resumed from a checkpoint of
    this dir continues its run and is allowed. Raises :class:`ConfigError` naming what is there."""
    if overwrite:
        return
    if train and ckpt_path is not None and _is_inside(Path(ckpt_path), output_dir):
        return
    found = existing_results(output_dir)
    if found:
        saved = [
            p
            for p in (output_dir / "checkpoints" / n for n in ("on_exception.ckpt", "last.ckpt"))
            if p.is_file()
        ]
        resume = f", resume its training (ckpt_path={saved[0]})" if saved and train else ""
        raise RunDirInUse(
            f"the run dir {output_dir} already holds results ({', '.join(found)}) that this run would "
            f"overwrite: choose another dir (hydra.run.dir=DIR){resume} or add overwrite=true"
        )


def keep_csv_history(log_dirs: Sequence[Path]) -> list[Path]:
    """Move each ``metrics.csv`` of a resumed run beside itself (``metrics.1.csv``, ``metrics.2.csv``, ...)
    before the CSV logger, which starts the file anew, writes; returns the files kept."""
    kept = []
    for log_dir in log_dirs:
        current = log_dir / "metrics.csv"
        if not current.is_file():
            continue
        index = 1
        while (log_dir / f"metrics.{index}.csv").exists():
            index += 1
        target = log_dir / f"metrics.{index}.csv"
        current.rename(target)
        kept.append(target)
    return kept


def set_aside_earlier_results(output_dir: Path) -> Path | None:
    """``overwrite=true``: move everything an earlier run left in ``output_dir`` (but earlier
    ``.previous-*`` folders) into ``output_dir/.previous-<time>/``; returns that folder, None when there
    was nothing. Log files the logging module holds open in the dir are closed first (they reopen anew)."""
    entries = [p for p in output_dir.iterdir() if not p.name.startswith(PREVIOUS_PREFIX)]
    if not entries:
        return None
    for handler in logging.getLogger().handlers:
        name = getattr(handler, "baseFilename", None)
        if name is not None and Path(name).parent.resolve() == output_dir.resolve():
            handler.close()
    stamp = time.strftime("%Y%m%d-%H%M%S")
    target = output_dir / f"{PREVIOUS_PREFIX}{stamp}"
    index = 1
    while target.exists():
        target = output_dir / f"{PREVIOUS_PREFIX}{stamp}.{index}"
        index += 1
    target.mkdir()
    for entry in entries:
        entry.rename(target / entry.name)
    return target


def write_run_record(output_dir: Path, task_cfg: DictConfig, hydra_cfg: DictConfig | None) -> None:
    """``output_dir/.hydra/{config,hydra,overrides}.yaml`` as Hydra writes them: the composed task
    config, the Hydra config and the command-line overrides (each file written atomically)."""
    from mscvp_lit.formats import atomic_open

    folder = output_dir / RECORD_DIR
    folder.mkdir(parents=True, exist_ok=True)
    overrides = list(hydra_cfg.overrides.task) if hydra_cfg is not None else []
    files = {
        "config.yaml": task_cfg,
        "hydra.yaml": OmegaConf.create({"hydra": hydra_cfg}) if hydra_cfg is not None else None,
        "overrides.yaml": OmegaConf.create(overrides),
    }
    for name, node in files.items():
        if node is None:
            continue
        with atomic_open(folder / name, "w") as handle:
            handle.write(OmegaConf.to_yaml(node))


class RunDirProbe(Callback):
    """A Hydra callback noting, before Hydra makes a single run's dir, whether it was already there:
    a run that stops at start-up removes a dir Hydra made for it (:func:`run_dir_was_made`), never one
    that was there before."""

    existed: bool | None = None

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        try:
            RunDirProbe.existed = Path(str(OmegaConf.select(config, "hydra.run.dir"))).exists()
        except Exception:  # an unresolvable dir: Hydra reports it itself
            RunDirProbe.existed = None


def run_dir_was_made() -> bool:
    """Whether Hydra made this single run's dir (it was not there before the run started)."""
    return RunDirProbe.existed is False
