"""``python -m mscvp_lit.tables collect SWEEP_DIR [--table NAME]``: print a paper table from a sweep.

Reads every job's metrics.json (and .hydra config/overrides) under SWEEP_DIR, prints the table in
the paper's layout as markdown (published numbers beside reproduced ones) and writes
``SWEEP_DIR/<table>.csv`` (``table3.csv``, ``table4.csv``: one file per table, so collecting another
table of the same sweep dir never overwrites the first). Exit status 0 when the table was written (whatever the runs' status), 2 on
bad input.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from mscvp_lit.tables.collect import collect, to_csv_text, to_markdown, write_atomic
from mscvp_lit.tables.paper import PaperTableError, available_tables, default_paper_dir, load_paper_table
from mscvp_lit.tables.runs import JobRecord, SweepDirError, read_sweep, sweep_table_choice


def choose_table(sweep_dir: Path, jobs: Sequence[JobRecord], paper_dir: Path, requested: str | None) -> str:
    """``requested``, else the sweep's ``table=`` choice, else the table sharing most experiments."""
    names = available_tables(paper_dir)
    if not names:
        raise PaperTableError(f"no paper tables (*.csv) in {paper_dir}")
    if requested is not None:
        if requested not in names:
            raise PaperTableError(f"unknown table '{requested}'; known: {', '.join(names)}")
        return requested
    choice = sweep_table_choice(sweep_dir)
    if choice is not None:
        # table4_train / table4_eval sweeps fill table4
        for name in sorted(names, key=len, reverse=True):
            if choice == name or choice.startswith(name + "_"):
                return name
    found = {job.experiment for job in jobs if job.experiment}
    overlap = {name: len(found & set(load_paper_table(name, paper_dir).experiments)) for name in names}
    best = max(names, key=lambda n: overlap[n])
    if overlap[best] == 0:
        raise PaperTableError(
            f"no job in {sweep_dir} belongs to a paper table (experiments found: {sorted(found) or 'none'}); "
            "pass --table"
        )
    return best


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m mscvp_lit.tables", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    c = sub.add_parser("collect", help="print a paper table from a sweep directory and write <table>.csv")
    c.add_argument("sweep_dir", type=Path, help="the sweep's directory (hydra.sweep.dir)")
    c.add_argument("--table", default=None, help="table1 ... table4 (default: from the sweep)")
    c.add_argument("--paper-dir", type=Path, default=None, help="directory of the published-table CSVs")
    c.add_argument("--output", type=Path, default=None, help="CSV to write (default: SWEEP_DIR/<table>.csv)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    paper_dir = args.paper_dir if args.paper_dir is not None else default_paper_dir()
    try:
        jobs = read_sweep(args.sweep_dir)
        name = choose_table(args.sweep_dir, jobs, paper_dir, args.table)
        table = collect(load_paper_table(name, paper_dir), jobs)
    except (SweepDirError, PaperTableError) as err:
        print(f"mscvp_lit.tables: error: {err}", file=sys.stderr)
        return 2
    output = args.output if args.output is not None else args.sweep_dir / f"{name}.csv"
    write_atomic(output, to_csv_text(table))
    sys.stdout.write(to_markdown(table))
    print(f"\n(written {output}; {len(jobs)} job(s) read from {args.sweep_dir})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
