"""Benchmark records: the JSON schema, validation, atomic writing and the printed table."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mscvp_lit.formats import atomic_open

# every record carries these keys; ``seconds`` is per reference view for forward/train records,
# per call for the others (see ``unit``); ``flops`` may be null where nothing is counted
REQUIRED_FIELDS: dict[str, tuple[type, ...]] = {
    "name": (str,),
    "status": (str,),
    "seconds": (int, float, type(None)),
    "peak_mem_bytes": (int, type(None)),
    "flops": (int, type(None)),
    "device": (str,),
    "dtype": (str,),
    "torch": (str,),
    "threads": (int,),
}
STATUSES = ("ok", "failed")


class RecordError(ValueError):
    """A benchmark record that does not follow the schema."""


def validate_record(record: dict[str, Any]) -> None:
    """Raise :class:`RecordError` naming the record and every field that is missing or mistyped."""
    name = record.get("name", "<unnamed>")
    problems = []
    for key, types in REQUIRED_FIELDS.items():
        if key not in record:
            problems.append(f"missing '{key}'")
        elif isinstance(record[key], bool) or not isinstance(record[key], types):
            problems.append(f"'{key}' has type {type(record[key]).__name__}")
    if record.get("status") not in STATUSES:
        problems.append(f"status {record.get('status')!r} is not one of {STATUSES}")
    if record.get("status") == "ok":
        seconds = record.get("seconds")
        if not isinstance(seconds, (int, float)) or seconds <= 0:
            problems.append(f"an ok record needs seconds > 0, got {seconds!r}")
    elif not record.get("error"):
        problems.append("a failed record needs an 'error' message")
    if problems:
        raise RecordError(f"benchmark record {name}: " + "; ".join(problems))


def write_records(path: str | Path, records: Sequence[dict[str, Any]]) -> Path:
    """Validate and write ``records`` as a JSON list, atomically (temp file in the same folder, rename)."""
    for record in records:
        validate_record(record)
    path = Path(path)
    with atomic_open(path, "w") as handle:
        json.dump(list(records), handle, indent=2, sort_keys=False)
        handle.write("\n")
    return path


def read_records(path: str | Path) -> list[dict[str, Any]]:
    """Load and validate a results file written by :func:`write_records`."""
    path = Path(path)
    try:
        records = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise RecordError(f"{path}: not valid JSON ({err})") from err
    if not isinstance(records, list):
        raise RecordError(f"{path}: expected a JSON list of records, got {type(records).__name__}")
    for record in records:
        validate_record(record)
    return records


def _format_bytes(value: int | None) -> str:
    return "-" if value is None else f"{value / 2**30:.2f} GiB"


def _format_rate(value: float | None, unit: str) -> str:
    if value is None:
        return "-"
    if unit == "FLOP/s":
        return f"{value / 1e9:.1f} GFLOP/s"
    return f"{value:.2f} {unit}"


def format_table(records: Sequence[dict[str, Any]]) -> str:
    """A fixed-width text table: name, status, wall and CPU seconds, peak memory, GFLOP, throughput, ..."""
    header = (
        "name",
        "status",
        "seconds",
        "cpu s",
        "peak mem",
        "GFLOP",
        "throughput",
        "device",
        "dtype",
        "threads",
    )
    rows = [header]
    for r in records:
        flops = r.get("flops")
        if r.get("flops_per_s") is not None:
            rate = _format_rate(r["flops_per_s"], "FLOP/s")
        elif r.get("throughput") is not None:
            rate = _format_rate(r["throughput"], r.get("throughput_unit", "/s"))
        else:
            rate = "-"
        seconds = r.get("seconds")
        rows.append(
            (
                r["name"],
                r["status"],
                "-" if seconds is None else f"{seconds:.3f}",
                "-" if r.get("cpu_seconds") is None else f"{r['cpu_seconds']:.3f}",
                _format_bytes(r.get("peak_mem_bytes")),
                "-" if flops is None else f"{flops / 1e9:.1f}",
                rate,
                r["device"],
                r["dtype"],
                str(r["threads"]),
            )
        )
    widths = [max(len(row[i]) for row in rows) for i in range(len(header))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip() for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    for r in records:
        if r["status"] != "ok":
            lines.append(f"{r['name']}: {str(r.get('error')).strip().splitlines()[0]}")
    return "\n".join(lines)
