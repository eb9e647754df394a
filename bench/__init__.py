"""Benchmarks: speed, peak memory and FLOP/s of the network, training step, data loading, fusion and
DTU evaluation. Run ``python -m bench --out bench/results.json [--only TEXT]``."""

from bench.inputs import dtu_like_batch
from bench.registry import RECORDS, select_records
from bench.report import read_records, validate_record, write_records

__all__ = ["RECORDS", "dtu_like_batch", "read_records", "select_records", "validate_record", "write_records"]
