"""Reading the job directories of a Hydra sweep: each job's metrics.json, config and overrides."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from omegaconf import OmegaConf

JobStatus = Literal["ok", "failed", "missing"]

# overrides that select the row and the repetition; any other override makes a run a variant
ROW_KEYS = frozenset({"experiment", "seed", "table"})


@dataclass
class JobRecord:
    """One job of a sweep.

    status: "ok" / "failed" from metrics.json; "missing" when the job dir has no metrics.json
            (the job was killed, is still running, or never reached the end).
    variant: the job's overrides other than experiment / seed / table (sorted), e.g. ("model/loss=released",).
    """

    job_dir: Path
    experiment: str | None
    seed: int | None
    status: JobStatus
    error: str | None = None
    variant: tuple[str, ...] = ()
    payload: dict[str, Any] = field(default_factory=dict)

    def value(self, key: str, top_level: bool = False) -> float | None:
        """A finite metric of an ``ok`` job, else None (not computed, null or not a number)."""
        if self.status != "ok":
            return None
        source = self.payload if top_level else self.payload.get("metrics") or {}
        raw = source.get(key) if isinstance(source, dict) else None
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            return None
        number = float(raw)
        return number if math.isfinite(number) else None


class SweepDirError(ValueError):
    """A sweep directory that does not exist or holds no jobs."""


def find_job_dirs(sweep_dir: Path) -> list[Path]:
    """Directories under ``sweep_dir`` holding a Hydra job (``.hydra/config.yaml``), sorted.

    submitit's own folder (``.submitit``) is skipped.
    """
    if not sweep_dir.is_dir():
        raise SweepDirError(f"sweep directory {sweep_dir} does not exist")
    found = []
    for config in sweep_dir.rglob(".hydra/config.yaml"):
        job_dir = config.parent.parent
        if ".submitit" in job_dir.relative_to(sweep_dir).parts:
            continue
        found.append(job_dir)
    return sorted(found)


def _read_overrides(job_dir: Path) -> list[str]:
    path = job_dir / ".hydra" / "overrides.yaml"
    if not path.is_file():
        return []
    loaded = OmegaConf.to_container(OmegaConf.load(path))
    return [str(item) for item in loaded] if isinstance(loaded, list) else []


def _override_key(override: str) -> str:
    return override.split("=", 1)[0].lstrip("+~")


def _config_value(job_dir: Path, key: str) -> Any:
    path = job_dir / ".hydra" / "config.yaml"
    try:
        config = OmegaConf.load(path)
    except Exception:  # a broken config only costs us the fallback name
        return None
    return OmegaConf.select(config, key, default=None, throw_on_missing=False)


def read_job(job_dir: Path) -> JobRecord:
    """Read one job dir; a job that wrote no (or an unreadable) metrics.json is never counted as ok."""
    overrides = _read_overrides(job_dir)
    variant = tuple(sorted(o for o in overrides if _override_key(o) not in ROW_KEYS))
    by_key = {_override_key(o): o.split("=", 1)[1] for o in overrides if "=" in o}
    experiment = _config_value(job_dir, "experiment_name") or by_key.get("experiment")
    seed = _config_value(job_dir, "seed")
    metrics_path = job_dir / "metrics.json"
    if not metrics_path.is_file():
        return JobRecord(job_dir, experiment, _as_int(seed), "missing", "no metrics.json", variant)
    try:
        payload = json.loads(metrics_path.read_text())
        if not isinstance(payload, dict):
            raise ValueError("top level is not an object")
    except (OSError, ValueError) as err:
        return JobRecord(
            job_dir, experiment, _as_int(seed), "failed", f"unreadable {metrics_path}: {err}", variant
        )
    status: JobStatus = "ok" if payload.get("status") == "ok" else "failed"
    error = payload.get("error") if status == "failed" else None
    if status == "failed" and not error:
        error = f"metrics.json status is {payload.get('status')!r}"
    return JobRecord(
        job_dir=job_dir,
        experiment=payload.get("experiment") or experiment,
        seed=_as_int(payload.get("seed", seed)),
        status=status,
        error=error,
        variant=variant,
        payload=payload,
    )


def _as_int(value: Any) -> int | None:
    try:
        return int(value)
    except (TypeError, ValueError):
        return None


def read_sweep(sweep_dir: Path) -> list[JobRecord]:
    """Every job of a sweep, in directory order."""
    return [read_job(job_dir) for job_dir in find_job_dirs(sweep_dir)]


def sweep_table_choice(sweep_dir: Path) -> str | None:
    """The ``table=`` the sweep was launched with, from its ``multirun.yaml`` (None if unknown)."""
    path = sweep_dir / "multirun.yaml"
    if not path.is_file():
        return None
    try:
        config = OmegaConf.load(path)
    except Exception:
        return None
    choice = OmegaConf.select(config, "hydra.runtime.choices.table", default=None, throw_on_missing=False)
    return str(choice) if choice else None
