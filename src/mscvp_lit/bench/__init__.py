"""Benchmarks: speed, peak memory and FLOP/s of the network, training step, data loading, fusion and
DTU evaluation. Run ``python -m mscvp_lit.bench --out bench/results.json [--only TEXT]``."""

from mscvp_lit.bench.inputs import dtu_like_batch
from mscvp_lit.bench.registry import RECORDS, select_records
from mscvp_lit.bench.report import read_records, validate_record, write_records

__all__ = ["RECORDS", "dtu_like_batch", "read_records", "select_records", "validate_record", "write_records"]
