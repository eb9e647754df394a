"""``python -m bench``: run the benchmark records, each in its own process, and write JSON.

Every record runs in a fresh subprocess so that its peak memory (RSS on CPU, allocated bytes on CUDA)
belongs to that measurement alone. The parent collects the records, writes them atomically to
``--out`` and prints a table. The exit status is 1 when a record failed (it is still written, with
``status: "failed"`` and the error), 0 otherwise, also when ``--only`` matches nothing or a record was
skipped (``status: "skipped"`` with the reason in ``skipped``, e.g. bf16 on a CPU that emulates it).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import traceback
from pathlib import Path
from typing import Any

import torch

from bench.forward import RunOptions
from bench.precision import RecordSkipped
from bench.registry import Record, find_record, select_records
from bench.report import format_profile, format_table, read_records, validate_record, write_records

# the checkout holding bench/, src/ and conf/
ROOT = Path(__file__).resolve().parents[1]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m bench", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("bench/results.json"), help="results JSON file")
    parser.add_argument(
        "--only", default=None, help="run the records whose name contains this text (several: a,b)"
    )
    parser.add_argument("--repeat", type=int, default=1, help="timed runs per record (after one warm-up)")
    parser.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    parser.add_argument("--threads", type=int, default=None, help="torch.set_num_threads (default: torch's)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random weights and inputs")
    parser.add_argument("--timeout", type=float, default=1800.0, help="seconds allowed per record")
    parser.add_argument(
        "--merge",
        action="store_true",
        help="keep the records already in --out, replacing those measured again (same name)",
    )
    parser.add_argument("--list", action="store_true", help="print the selected record names and exit")
    parser.add_argument(
        "--profile",
        action="store_true",
        help="records that support it (reconstruct_view_*) add a per-stage profile, printed as a table",
    )
    parser.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--worker-out", type=Path, default=None, help=argparse.SUPPRESS)
    return parser


def source_revision() -> str | None:
    """``git`` commit of this checkout (``+dirty`` with local changes in src/ or conf/), if any."""
    if not (ROOT / ".git").exists():
        return None
    try:
        commit = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
        )
        dirty = subprocess.run(
            ["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no", "--", "src", "conf"],
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    if commit.returncode != 0:
        return None
    return commit.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def environment_fields(device: str) -> dict[str, Any]:
    """Fields every record carries about where it ran."""
    fields: dict[str, Any] = {
        "device": device,
        "torch": torch.__version__,
        "threads": torch.get_num_threads(),
    }
    fields["source_revision"] = source_revision()
    if device == "cuda" and torch.cuda.is_available():
        fields["device_name"] = torch.cuda.get_device_name()
    fields["cpu_capability"] = torch.backends.cpu.get_cpu_capability()
    return fields


def run_options(args: argparse.Namespace) -> RunOptions:
    return RunOptions(device=args.device, repeat=args.repeat, seed=args.seed, profile=args.profile)


def run_in_this_process(record: Record, options: RunOptions) -> dict[str, Any]:
    """Measure ``record`` here and return its complete, validated entry."""
    if options.device == "cuda" and not torch.cuda.is_available():
        raise RuntimeError("--device cuda was given but torch.cuda.is_available() is False")
    fields = record.run(options)
    entry: dict[str, Any] = {"name": record.name, "status": "ok", **environment_fields(options.device)}
    entry.update(fields)
    entry["repeat"] = options.repeat
    validate_record(entry)
    return entry


def failed_entry(record: Record, options: RunOptions, error: str) -> dict[str, Any]:
    return {
        "name": record.name,
        "status": "failed",
        "error": error,
        "seconds": None,
        "peak_mem_bytes": None,
        "flops": None,
        "dtype": record.dtype,
        **environment_fields(options.device),
    }


def skipped_entry(record: Record, options: RunOptions, reason: str) -> dict[str, Any]:
    """A record that was not measured here, with the reason (``skipped``) instead of numbers."""
    return {
        "name": record.name,
        "status": "skipped",
        "skipped": reason,
        "seconds": None,
        "peak_mem_bytes": None,
        "flops": None,
        "dtype": record.dtype,
        **environment_fields(options.device),
    }


def run_in_subprocess(record: Record, args: argparse.Namespace) -> dict[str, Any]:
    """Measure ``record`` in a fresh interpreter; a crash, a timeout or bad output gives a failed entry."""
    options = run_options(args)
    fd, tmp = tempfile.mkstemp(prefix=f"bench-{record.name}-", suffix=".json")
    os.close(fd)
    command = [
        sys.executable, "-m", "bench", "--worker", record.name, "--worker-out", tmp,
        "--device", args.device, "--repeat", str(args.repeat), "--seed", str(args.seed),
    ]  # fmt: skip
    if args.threads is not None:
        command += ["--threads", str(args.threads)]
    if args.profile:
        command.append("--profile")
    try:
        # ``bench`` is importable from the checkout root whatever the caller's working directory
        pythonpath = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
        env = {**os.environ, "PYTHONPATH": pythonpath}
        completed = subprocess.run(
            command, capture_output=True, text=True, timeout=args.timeout, check=False, env=env
        )
        if completed.returncode != 0:
            lines = [ln for ln in completed.stderr.strip().splitlines() if ln.strip()]
            tail = lines[-1] if lines else f"exit status {completed.returncode}"
            sys.stderr.write(completed.stderr[-4000:])
            return failed_entry(record, options, f"worker exited with status {completed.returncode}: {tail}")
        text = Path(tmp).read_text()
        if not text.strip():
            return failed_entry(record, options, "worker wrote no record")
        entry = json.loads(text)
        if entry.get("status") == "failed":
            sys.stderr.write(completed.stderr[-4000:])  # the worker's traceback
        return entry
    except json.JSONDecodeError as err:
        return failed_entry(record, options, f"worker wrote an unreadable record ({err})")
    except subprocess.TimeoutExpired:
        return failed_entry(record, options, f"timed out after {args.timeout:.0f} s")
    finally:
        Path(tmp).unlink(missing_ok=True)


def worker_main(args: argparse.Namespace) -> int:
    """Child process: measure one record and write it to ``--worker-out``."""
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    record = find_record(args.worker)
    options = run_options(args)
    try:
        entry = run_in_this_process(record, options)
    except RecordSkipped as skip:
        entry = skipped_entry(record, options, skip.reason)
    except Exception as err:
        traceback.print_exc()
        entry = failed_entry(record, options, f"{type(err).__name__}: {err}")
    args.worker_out.write_text(json.dumps(entry))
    return 0


def previous_records(path: Path, replaced: set[str]) -> list[dict[str, Any]]:
    """The records of an existing results file except those named in ``replaced`` (none if no file)."""
    if not path.exists():
        return []
    return [r for r in read_records(path) if r["name"] not in replaced]


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.repeat < 1:
        raise SystemExit(f"--repeat must be >= 1, got {args.repeat}")
    if args.worker is not None:
        if args.worker_out is None:
            raise SystemExit("--worker needs --worker-out")
        return worker_main(args)
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    records = select_records(args.only)
    if args.list:
        print("\n".join(r.name for r in records))
        return 0
    if not records:
        print(f"no benchmark record matches --only {args.only!r}", file=sys.stderr)
    kept = previous_records(args.out, {r.name for r in records}) if args.merge else []
    results: list[dict[str, Any]] = []
    for record in records:
        print(f"[bench] {record.name} ...", file=sys.stderr, flush=True)
        entry = run_in_subprocess(record, args)
        results.append(entry)
        seconds = entry.get("seconds")
        summary = f"{seconds:.3f} s" if isinstance(seconds, (int, float)) else entry.get("error")
        if entry["status"] == "skipped":
            summary = entry["skipped"]
        print(f"[bench] {record.name}: {entry['status']} ({summary})", file=sys.stderr, flush=True)
        # keep what is done so far if a later record takes the machine down
        write_records(args.out, kept + results)
    path = write_records(args.out, kept + results)
    if results:
        print(format_table(results))
    for entry in results:
        if entry.get("profile"):
            print(f"\n{entry['name']}: per-stage profile\n{format_profile(entry)}")
    print(f"wrote {len(results)} record(s) to {path}")
    return 1 if any(r["status"] == "failed" for r in results) else 0
