"""The end-of-sweep report: one row per job of a multirun with its status (ok / failed with the first
line of its error / not run), and the command that reruns only the rows that are not ok.

:class:`SweepReport` is a Hydra callback (``conf/hydra/default.yaml``); it reads each job's
``metrics.json`` from the sweep dir, so it works with every launcher. ``python -m mscvp_lit`` exits with
status 1 when a row of the sweep it ran is not ok (:func:`last_sweep_failed`).
"""

from __future__ import annotations

import json
import shlex
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

_LAST_ROWS: list[SweepRow] | None = None

# overrides that change how a sweep is run, not which job a row is
_RUN_KEYS = ("sweep.", "overwrite=")


@dataclass(frozen=True)
class SweepRow:
    """One job of a sweep: its name (job dir, or overrides when it never started) and its status."""

    name: str
    status: str  # ok | failed | not run
    detail: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def _job_key(overrides: Sequence[str]) -> frozenset[str]:
    return frozenset(o for o in overrides if not o.startswith(_RUN_KEYS))


def planned_jobs(config: DictConfig) -> list[list[str]] | None:
    """The override list of every job Hydra's basic sweeper makes of this sweep (None for others)."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    sweeper = OmegaConf.select(config, "hydra.sweeper", default=None)
    if sweeper is None or "BasicSweeper" not in str(sweeper.get("_target_", "")):
        return None
    params = sweeper.get("params") or {}
    arguments = [f"{key}={value}" for key, value in params.items()]
    arguments += list(OmegaConf.select(config, "hydra.overrides.task", default=[]) or [])
    try:
        parsed = OverridesParser.create().parse_overrides(arguments)
        batches = BasicSweeper.split_arguments(parsed, sweeper.get("max_batch_size"))
    except Exception:  # an unusual sweep: report the job dirs found instead
        return None
    return [list(job) for batch in batches for job in batch]


def _job_dirs(sweep_dir: Path) -> dict[frozenset[str], Path]:
    found = {}
    for overrides_file in sorted(sweep_dir.glob("*/.hydra/overrides.yaml")):
        try:
            overrides = OmegaConf.to_container(OmegaConf.load(overrides_file))
        except Exception:
            continue
        if isinstance(overrides, list):
            found[_job_key([str(o) for o in overrides])] = overrides_file.parent.parent
    return found


def _first_line(text: Any) -> str:
    lines = str(text or "").strip().splitlines()
    return lines[0][:160] if lines else ""


def job_status(job_dir: Path) -> tuple[str, str]:
    """``(status, detail)`` of one job dir from its metrics.json."""
    try:
        record = json.loads((job_dir / "metrics.json").read_text())
    except (OSError, ValueError):
        return "not run", "no metrics.json (stopped before it finished)"
    status = str(record.get("status")) if isinstance(record, dict) else "?"
    if status == "ok":
        return "ok", ""
    return "failed", _first_line(record.get("error") if isinstance(record, dict) else "")


def sweep_rows(sweep_dir: Path, planned: Sequence[Sequence[str]] | None) -> list[SweepRow]:
    """A row per planned job (per job dir found when the plan is unknown), in launch order."""
    dirs = _job_dirs(sweep_dir)
    if planned is None:
        return [SweepRow(d.name, *job_status(d)) for d in sorted(dirs.values(), key=lambda p: p.name)]
    shared = set.intersection(*(set(job) for job in planned)) if planned else set()
    rows = []
    for job in planned:
        job_dir = dirs.get(_job_key(job))
        if job_dir is None:
            name = " ".join(o for o in job if o not in shared) or " ".join(job)
            rows.append(SweepRow(name, "not run", "no job dir"))
        else:
            rows.append(SweepRow(job_dir.name, *job_status(job_dir)))
    return rows


def rerun_command(sweep_dir: Path, argv: Sequence[str]) -> str:
    """The command line that reruns the failed and missing rows into ``sweep_dir``."""
    kept = [a for a in argv if not a.startswith(("hydra.sweep.dir=", "sweep.skip_done="))]
    args = [*kept, f"hydra.sweep.dir={sweep_dir}", "sweep.skip_done=true"]
    return " ".join(["python", "-m", "mscvp_lit", *(shlex.quote(a) for a in args)])


def format_report(rows: Sequence[SweepRow], sweep_dir: Path, argv: Sequence[str]) -> str:
    """The report as plain text: a line per row, a count, and the rerun command when a row is not ok."""
    width = max((len(row.name) for row in rows), default=4)
    lines = [f"sweep {sweep_dir}: {len(rows)} job(s)"]
    for row in rows:
        detail = f"  {row.detail}" if row.detail and not row.ok else ""
        lines.append(f"  {row.name:<{width}}  {row.status}{detail}")
    bad = [row for row in rows if not row.ok]
    counts = {status: sum(r.status == status for r in rows) for status in ("ok", "failed", "not run")}
    lines.append("  " + ", ".join(f"{n} {status}" for status, n in counts.items()))
    if bad:
        lines.append(f"rerun the {len(bad)} row(s) that are not ok: {rerun_command(sweep_dir, argv)}")
    return "\n".join(lines)


def last_sweep_failed() -> bool:
    """Whether the sweep this process ran last has a row that is not ok."""
    return _LAST_ROWS is not None and any(not row.ok for row in _LAST_ROWS)


class SweepReport(Callback):
    """Hydra callback: prints :func:`format_report` when a multirun ends."""

    def __init__(self) -> None:
        self.planned: list[list[str]] | None = None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        self.planned = planned_jobs(config)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        global _LAST_ROWS
        sweep_dir = Path(str(config.hydra.sweep.dir)).resolve()
        rows = sweep_rows(sweep_dir, self.planned)
        _LAST_ROWS = rows
        print(format_report(rows, sweep_dir, sys.argv[1:]), flush=True)
