"""Turning a sweep's jobs into the paper's table: published numbers beside reproduced ones.

Each paper row is matched to the jobs whose experiment is the row's experiment. With several seeds
a cell is ``mean ± std`` (sample standard deviation) over the jobs that finished; a row without any
finished job shows ``failed`` (some job failed) or ``missing`` (no job, or none that wrote metrics.json)
instead of numbers. A finished job without a metric (e.g. point-cloud metrics on data without DTU
ground truth) shows ``n/a``.
"""

from __future__ import annotations

import csv
import io
import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from mscvp_lit.formats import atomic_open
from mscvp_lit.tables.paper import EXTRA_METRICS, METRICS, PaperRow, PaperTable
from mscvp_lit.tables.runs import JobRecord


@dataclass(frozen=True)
class Cell:
    """A reproduced value: ``n`` finite values summarised by mean and std, or a status word."""

    mean: float | None
    std: float | None
    n: int
    status: str  # "ok", "n/a", "failed", "missing"

    def text(self, digits: int) -> str:
        if self.mean is None:
            return self.status
        value = f"{self.mean:.{digits}f}"
        if self.n > 1 and self.std is not None:
            value += f" ± {self.std:.{digits}f}"
        return value


@dataclass(frozen=True)
class TableRow:
    """One row of the reproduced table."""

    paper: PaperRow
    variant: tuple[str, ...]
    jobs: tuple[JobRecord, ...]
    cells: dict[str, Cell]

    @property
    def status(self) -> str:
        """``ok`` (all jobs finished), ``partial``, ``failed`` (none finished, some failed) or ``missing``."""
        statuses = [job.status for job in self.jobs]
        if not statuses:
            return "missing"
        if all(s == "ok" for s in statuses):
            return "ok"
        if any(s == "ok" for s in statuses):
            return "partial"
        return "failed" if "failed" in statuses else "missing"


@dataclass(frozen=True)
class CollectedTable:
    """A paper table filled with a sweep's results."""

    paper: PaperTable
    metric_columns: tuple[str, ...]
    rows: tuple[TableRow, ...]
    other_jobs: tuple[JobRecord, ...]
    common_overrides: tuple[str, ...] = ()


def summarise(jobs: Sequence[JobRecord], metric: str) -> Cell:
    """Mean ± std of one metric over the finished jobs of a row."""
    spec = METRICS[metric]
    finished = [job for job in jobs if job.status == "ok"]
    if not finished:
        failed = any(job.status == "failed" for job in jobs)
        return Cell(None, None, 0, "failed" if failed else "missing")
    values = [v * spec.scale for job in finished if (v := job.value(spec.key, spec.top_level)) is not None]
    if not values:
        return Cell(None, None, 0, "n/a")
    std = statistics.stdev(values) if len(values) > 1 else None
    return Cell(statistics.fmean(values), std, len(values), "ok")


def collect(paper: PaperTable, jobs: Sequence[JobRecord]) -> CollectedTable:
    """Match jobs to the paper's rows by experiment name.

    Overrides shared by every job of the table (``debug=smoke``, ``data.root=...``) are reported once;
    a row whose jobs differ in other overrides (e.g. ``model/loss=released``) repeats once per variant.
    """
    metric_columns = tuple(paper.metric_columns) + tuple(
        m for m in EXTRA_METRICS if m not in paper.metric_columns
    )
    row_experiments = set(paper.experiments)
    table_jobs = [job for job in jobs if job.experiment in row_experiments]
    common = set.intersection(*(set(job.variant) for job in table_jobs)) if table_jobs else set()
    table_jobs = [
        replace(job, variant=tuple(v for v in job.variant if v not in common)) for job in table_jobs
    ]
    rows: list[TableRow] = []
    for paper_row in paper.rows:
        mine = [job for job in table_jobs if paper_row.experiment and job.experiment == paper_row.experiment]
        variants = sorted({job.variant for job in mine}) or [()]
        for variant in variants:
            selected = tuple(job for job in mine if job.variant == variant)
            if paper_row.experiment is None:
                cells = {m: Cell(None, None, 0, "") for m in metric_columns}
            else:
                cells = {m: summarise(selected, m) for m in metric_columns}
            rows.append(TableRow(paper_row, variant, selected, cells))
    others = tuple(job for job in jobs if job.experiment not in row_experiments)
    return CollectedTable(paper, metric_columns, tuple(rows), others, tuple(sorted(common)))


def _published_text(value: float | None, digits: int) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def _runs_text(row: TableRow) -> str:
    if row.paper.experiment is None:
        return ""
    if not row.jobs:
        return "no job"
    counts = {s: sum(job.status == s for job in row.jobs) for s in ("ok", "failed", "missing")}
    parts = [f"{counts['ok']} ok"]
    parts += [f"{counts[s]} {s}" for s in ("failed", "missing") if counts[s]]
    return ", ".join(parts)


def _row_label(row: TableRow, table: CollectedTable) -> list[str]:
    labels = [row.paper.descriptors[c] for c in table.paper.descriptor_columns]
    experiment = row.paper.experiment or ""
    if row.variant:
        experiment += " [" + " ".join(row.variant) + "]"
    return [*labels, experiment]


def to_markdown(table: CollectedTable) -> str:
    """The table in the paper's layout: descriptors, then ``paper`` / ``ours`` per metric."""
    header = [c.replace("_", " ") for c in table.paper.descriptor_columns] + ["experiment"]
    for m in table.metric_columns:
        label = METRICS[m].label
        if m in table.paper.metric_columns:
            header += [f"{label} paper", f"{label} ours"]
        else:
            header.append(f"{label} ours")
    header.append("runs")
    lines = [f"### {table.paper.title}", "", "| " + " | ".join(header) + " |"]
    lines.append("|" + "|".join("---" for _ in header) + "|")
    for row in table.rows:
        cells = _row_label(row, table)
        for m in table.metric_columns:
            digits = METRICS[m].digits
            if m in table.paper.metric_columns:
                cells.append(_published_text(row.paper.published[m], digits))
            cells.append(row.cells[m].text(digits))
        cells.append(_runs_text(row))
        lines.append("| " + " | ".join(cells) + " |")
    notes = _notes(table)
    if notes:
        lines += ["", *notes]
    return "\n".join(lines) + "\n"


def _notes(table: CollectedTable) -> list[str]:
    notes = []
    if table.common_overrides:
        notes.append("- overrides of every run: " + " ".join(table.common_overrides))
    for row in table.rows:
        for job in row.jobs:
            if job.status != "ok":
                notes.append(
                    f"- {job.experiment} seed {job.seed}: {job.status} ({job.error}) in {job.job_dir}"
                )
    if any(row.cells.get("mem_mb") and row.cells["mem_mb"].mean is not None for row in table.rows):
        kinds = {
            str(job.payload.get("peak_memory_kind"))
            for row in table.rows
            for job in row.jobs
            if job.status == "ok"
        }
        if kinds - {"cuda"}:
            notes.append(
                f"- memory kinds in this sweep: {sorted(kinds)} ('rss' is host memory, not GPU memory)"
            )
    for job in table.other_jobs:
        detail = f" ({job.error})" if job.status != "ok" else ""
        notes.append(
            f"- other job (not a row of this table): {job.experiment} seed {job.seed}: {job.status}{detail}"
        )
    return notes


def to_csv_text(table: CollectedTable) -> str:
    """Machine-readable form: one line per row, ``<metric>_paper/_mean/_std/_n/_status`` per metric."""
    header = [*table.paper.descriptor_columns, "experiment", "variant", "status", "runs_ok", "runs_failed"]
    header += ["runs_missing", "seeds"]
    for m in table.metric_columns:
        header += [f"{m}_paper", f"{m}_mean", f"{m}_std", f"{m}_n", f"{m}_status"]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for row in table.rows:
        reproduced = row.paper.experiment is not None
        line: list[object] = [row.paper.descriptors[c] for c in table.paper.descriptor_columns]
        line += [row.paper.experiment or "", " ".join(row.variant), row.status if reproduced else ""]
        line += [sum(job.status == s for job in row.jobs) for s in ("ok", "failed", "missing")]
        line.append(" ".join(str(s) for s in sorted({job.seed for job in row.jobs if job.seed is not None})))
        for m in table.metric_columns:
            cell = row.cells[m]
            line.append(_csv_number(row.paper.published.get(m)))
            line += [_csv_number(cell.mean), _csv_number(cell.std), cell.n, cell.status]
        writer.writerow(line)
    return buffer.getvalue()


def _csv_number(value: float | None) -> str:
    return "" if value is None or not math.isfinite(value) else repr(float(value))


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file in the same directory and a rename."""
    with atomic_open(path, "w", newline="") as stream:
        stream.write(text)
