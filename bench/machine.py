"""What the machine can do: dense matrix-multiply FLOP/s, the reference for convolution-bound records."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import torch

from bench.forward import DTYPES, RunOptions
from bench.measure import flops_per_second, measure_runs
from bench.precision import RecordSkipped, bf16_emulation, skipped_variant


@dataclass(frozen=True)
class GemmSpec:
    """Square ``size x size`` matrix products, in each of ``dtypes``."""

    size: int = 4096
    dtypes: tuple[str, ...] = ("float32", "bfloat16")


def run_gemm_peak(spec: GemmSpec, options: RunOptions) -> dict[str, Any]:
    """Seconds and FLOP/s of one ``size^3`` matmul per dtype (median of ``repeat`` after a warm-up).

    The first measured dtype's figures are the record's ``seconds`` / ``flops_per_s``; ``variants``
    holds all.
    A reference for the convolution-bound records, not a strict bound: oneDNN's best convolutions
    run faster than a large float32 matmul on some CPUs. Where bf16 is emulated its variant is skipped
    (``{"skipped": reason}``).
    """
    device = torch.device(options.device)
    generator = torch.Generator().manual_seed(options.seed)
    emulated = bf16_emulation(device)
    variants: dict[str, dict[str, Any]] = {}
    for name in spec.dtypes:
        if name == "bfloat16" and emulated:
            variants[name] = skipped_variant(emulated)
            continue
        a = torch.randn(spec.size, spec.size, generator=generator).to(device, DTYPES[name])
        b = torch.randn(spec.size, spec.size, generator=generator).to(device, DTYPES[name])
        runs = measure_runs(functools.partial(torch.matmul, a, b), device, max(options.repeat, 3), True)
        variants[name] = {
            "seconds": runs.seconds,
            "flops": runs.flops,
            "flops_per_s": flops_per_second(runs.flops, runs.seconds),
        }
    measured = [name for name in spec.dtypes if "skipped" not in variants[name]]
    if not measured:
        raise RecordSkipped(str(emulated))
    first = variants[measured[0]]
    return {
        "seconds": first["seconds"],
        "flops": first["flops"],
        "flops_per_s": first["flops_per_s"],
        "peak_mem_bytes": None,
        "dtype": measured[0],
        "size": spec.size,
        "variants": variants,
        "unit": f"seconds per {spec.size}x{spec.size} matmul",
    }
