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
STATUSES = ("ok", "failed", "skipped")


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
    status = record.get("status")
    if status == "ok":
        seconds = record.get("seconds")
        if not isinstance(seconds, (int, float)) or seconds <= 0:
            problems.append(f"an ok record needs seconds > 0, got {seconds!r}")
    elif status == "failed" and not record.get("error"):
        problems.append("a failed record needs an 'error' message")
    elif status == "skipped":
        if not _is_reason(record.get("skipped")):
            problems.append("a skipped record needs the reason as a non-empty string 'skipped'")
        if record.get("seconds") is not None:
            problems.append("a skipped record has seconds null")
    for variant, fields in skipped_variants(record).items():
        if not _is_reason(fields["skipped"]):
            problems.append(f"variant {variant!r} needs the reason as a non-empty string 'skipped'")
    if problems:
        raise RecordError(f"benchmark record {name}: " + "; ".join(problems))


def _is_reason(value: object) -> bool:
    return isinstance(value, str) and bool(value.strip())


def skipped_variants(record: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The entries of the record's ``variants`` that were not measured (they carry ``skipped``)."""
    variants = record.get("variants")
    if not isinstance(variants, dict):
        return {}
    return {k: v for k, v in variants.items() if isinstance(v, dict) and "skipped" in v}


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
        if r["status"] == "failed":
            lines.append(f"{r['name']}: {str(r.get('error')).strip().splitlines()[0]}")
        elif r["status"] == "skipped":
            lines.append(f"{r['name']}: skipped: {r['skipped']}")
        by_reason: dict[str, list[str]] = {}
        for variant, fields in skipped_variants(r).items():
            by_reason.setdefault(str(fields["skipped"]), []).append(variant)
        for reason, variants in by_reason.items():
            lines.append(f"{r['name']}: variant(s) {', '.join(variants)} skipped: {reason}")
    return "\n".join(lines)


def format_profile(record: dict[str, Any]) -> str:
    """A record's ``profile`` (``--profile``) as Markdown tables: seconds and share per stage, the split per
    pyramid level, and the operators with the most self time."""
    profile = record["profile"]
    stages = profile["stages"]
    lines = ["| stage | seconds | share | CPU seconds | CPU share |", "|---|---:|---:|---:|---:|"]
    lines += [
        f"| {name} | {s['seconds']:.3f} | {100 * s['share']:.1f} % | {s['cpu_seconds']:.3f} "
        f"| {100 * s['cpu_share']:.1f} % |"
        for name, s in stages.items()
    ]
    lines.append(
        f"| **total** | **{profile['seconds']:.3f}** | 100 % | **{profile['cpu_seconds']:.3f}** | 100 % |"
    )
    levels = profile["levels"]
    labels = [name for name in stages if any(name in level["seconds"] for level in levels)]
    if labels:
        lines += ["", "| level (coarsest first), wall / CPU s | " + " | ".join(labels) + " |"]
        lines.append("|---|" + "---:|" * len(labels))
        for index, level in enumerate(levels):
            wall, cpu = level["seconds"], level["cpu_seconds"]
            cells = " | ".join(f"{wall.get(name, 0.0):.3f} / {cpu.get(name, 0.0):.3f}" for name in labels)
            lines.append(f"| {index} | {cells} |")
    if profile.get("top_ops"):
        lines += ["", "| operator (one depth map) | self seconds | share | calls |", "|---|---:|---:|---:|"]
        lines += [
            f"| `{op['name']}` | {op['self_seconds']:.3f} | {100 * op['share']:.1f} % | {op['calls']} |"
            for op in profile["top_ops"]
        ]
    return "\n".join(lines)
