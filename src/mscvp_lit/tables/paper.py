"""The published tables (``paper_tables/<table>.csv`` beside this module) and what each column means.

A paper-table CSV has one line per row of the paper's table: an ``experiment`` column naming the
``conf/experiment`` file that reproduces the row (empty for rows quoted from other publications),
descriptive columns (method name, strategy, resolutions, ...) and metric columns with the published
values (empty where the paper gives none).
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Metric:
    """One numeric column: how to read it from a run's metrics.json and how to print it.

    key:    ``metrics.json["metrics"]`` entry (e.g. ``test/acc``), or a top-level field name.
    scale:  factor applied to the raw value (bytes -> MB).
    """

    name: str
    label: str
    key: str
    top_level: bool = False
    scale: float = 1.0
    digits: int = 3


# The columns a reproduced table can show. Paper columns use the same names in the CSVs.
METRICS: dict[str, Metric] = {
    m.name: m
    for m in (
        Metric("acc", "acc.", "test/acc"),
        Metric("comp", "comp.", "test/comp"),
        Metric("overall", "overall", "test/overall"),
        Metric("mem_mb", "mem. (MB)", "peak_memory_bytes", top_level=True, scale=1.0 / 2**20, digits=0),
        Metric("runtime_s", "runtime (s)", "test_seconds_per_view", top_level=True),
        # depth-map metrics: not in the paper, but available on every dataset (also synthetic smoke runs)
        Metric("mae", "depth MAE", "test/mae"),
        Metric("thres2mm", "< 2 mm", "test/thres2mm"),
    )
}

# depth-map columns appended to every reproduced table
EXTRA_METRICS = ("mae", "thres2mm")

TABLE_TITLES = {
    "table1": "Table 1: Quantitative results on DTU (mm)",
    "table2": "Table 2: Different depth hypothesis strategies (DTU, mm)",
    "table3": "Table 3: Ablation study on DTU (mm)",
    "table4": "Table 4: Training and evaluation resolution (DTU, mm; memory and runtime per view)",
}


class PaperTableError(ValueError):
    """A paper-table CSV that is missing or malformed."""


@dataclass(frozen=True)
class PaperRow:
    """One row of a published table."""

    experiment: str | None
    descriptors: dict[str, str]
    published: dict[str, float | None]


@dataclass(frozen=True)
class PaperTable:
    """A published table: its descriptive columns, metric columns and rows in the paper's order."""

    name: str
    title: str
    descriptor_columns: tuple[str, ...]
    metric_columns: tuple[str, ...]
    rows: tuple[PaperRow, ...]

    @property
    def experiments(self) -> list[str]:
        """Experiment names of the rows this project reproduces, in table order."""
        return [row.experiment for row in self.rows if row.experiment]


# the published tables, shipped inside the package
PAPER_TABLES_DIR = Path(__file__).resolve().parent / "paper_tables"


def default_paper_dir() -> Path:
    """``$MSCVP_PAPER_TABLES`` if set, else the packaged :data:`PAPER_TABLES_DIR`."""
    env = os.environ.get("MSCVP_PAPER_TABLES")
    if env:
        return Path(env)
    return PAPER_TABLES_DIR


def _parse_number(text: str, path: Path, line: int, column: str) -> float | None:
    text = text.strip()
    if text in ("", "-"):
        return None
    try:
        value = float(text)
    except ValueError:
        raise PaperTableError(f"{path}:{line}: column '{column}' must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise PaperTableError(f"{path}:{line}: column '{column}' is not finite ({text!r})")
    return value


def load_paper_table(name: str, paper_dir: Path | None = None) -> PaperTable:
    """Read ``<paper_dir>/<name>.csv``; metric columns are those named in :data:`METRICS`."""
    directory = paper_dir if paper_dir is not None else default_paper_dir()
    path = directory / f"{name}.csv"
    if not path.is_file():
        raise PaperTableError(f"paper table '{name}' not found: {path} does not exist")
    with path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        header = reader.fieldnames or []
        if "experiment" not in header:
            raise PaperTableError(f"{path}: the header must have an 'experiment' column, got {header}")
        metric_columns = tuple(c for c in header if c in METRICS)
        if not metric_columns:
            raise PaperTableError(f"{path}: no metric column (expected some of {sorted(METRICS)})")
        descriptor_columns = tuple(c for c in header if c != "experiment" and c not in METRICS)
        rows = []
        seen: set[str] = set()
        for line, record in enumerate(reader, start=2):
            if None in record or any(record.get(c) is None for c in header):
                raise PaperTableError(f"{path}:{line}: expected {len(header)} fields")
            experiment = record["experiment"].strip() or None
            if experiment is not None:
                if experiment in seen:
                    raise PaperTableError(f"{path}:{line}: experiment '{experiment}' appears twice")
                seen.add(experiment)
            rows.append(
                PaperRow(
                    experiment=experiment,
                    descriptors={c: record[c].strip() for c in descriptor_columns},
                    published={c: _parse_number(record[c], path, line, c) for c in metric_columns},
                )
            )
    if not rows:
        raise PaperTableError(f"{path}: no rows")
    return PaperTable(
        name=name,
        title=TABLE_TITLES.get(name, name),
        descriptor_columns=descriptor_columns,
        metric_columns=metric_columns,
        rows=tuple(rows),
    )


def available_tables(paper_dir: Path | None = None) -> list[str]:
    """Names of the paper tables found in ``paper_dir`` (``table1``, ``table2``, ...)."""
    directory = paper_dir if paper_dir is not None else default_paper_dir()
    return sorted(p.stem for p in directory.glob("*.csv"))
