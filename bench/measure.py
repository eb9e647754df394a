"""Timing, FLOP counting and peak-memory helpers shared by every benchmark record."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch.utils.flop_counter import FlopCounterMode

from mscvp_lit.machine.runtime import peak_memory, reset_peak_memory


def synchronize(device: torch.device) -> None:
    """Wait for queued kernels so that wall-clock time covers the work (no-op on CPU)."""
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def current_rss_bytes() -> int:
    """Resident set size of this process now (0 where /proc is unavailable)."""
    status = Path("/proc/self/status")
    if status.is_file():
        for line in status.read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    return 0


def start_memory_window(device: torch.device) -> int:
    """Restart peak-memory tracking; returns the memory already in use (RSS, or CUDA allocated bytes)."""
    if device.type == "cuda":
        torch.cuda.synchronize(device)
        torch.cuda.reset_peak_memory_stats(device)
        reset_peak_memory()
        return int(torch.cuda.memory_allocated(device))
    reset_peak_memory()
    return current_rss_bytes()


def memory_window_peak(device: torch.device) -> tuple[int, str]:
    """``(bytes, kind)``: peak since :func:`start_memory_window` ("cuda" allocated or "rss")."""
    if device.type == "cuda":
        torch.cuda.synchronize(device)
        return int(torch.cuda.max_memory_allocated(device)), "cuda"
    return peak_memory()


def autocast_context(device: torch.device, dtype: torch.dtype) -> AbstractContextManager[Any]:
    """``torch.autocast`` for a reduced-precision dtype; a null context for float32."""
    if dtype == torch.float32:
        return nullcontext()
    return torch.autocast(device.type, dtype=dtype)


def time_runs(fn: Callable[[], Any], device: torch.device, repeat: int) -> tuple[list[float], list[float]]:
    """Wall-clock and process CPU seconds (all threads) of ``repeat`` consecutive calls of ``fn``.

    On a shared machine the wall time grows with the load; the CPU time much less so.
    """
    if repeat < 1:
        raise ValueError(f"repeat must be >= 1, got {repeat}")
    wall, cpu = [], []
    for _ in range(repeat):
        synchronize(device)
        start, start_cpu = time.perf_counter(), time.process_time()
        fn()
        synchronize(device)
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return wall, cpu


def count_flops(fn: Callable[[], Any]) -> tuple[int, Any]:
    """Run ``fn`` once under ``FlopCounterMode``; returns (total FLOPs, fn's result).

    FLOPs are those torch's counter knows (matmul, convolutions and their backward, 2 per MAC);
    grid_sample, softmax and element-wise ops are not counted.
    """
    counter = FlopCounterMode(display=False)
    with counter:
        result = fn()
    return int(counter.get_total_flops()), result


def flops_per_second(flops: int | None, seconds: float | None) -> float | None:
    if flops is None or not seconds or seconds <= 0:
        return None
    return flops / seconds


@dataclass
class Measurement:
    """Timed runs of one workload: wall and CPU seconds per run, FLOPs of one call, its last result,
    and the peak memory since the caller's :func:`start_memory_window` (see :func:`measure_runs`)."""

    wall: list[float]
    cpu: list[float]
    flops: int
    result: Any
    peak_mem_bytes: int
    peak_mem_kind: str

    @property
    def seconds(self) -> float:
        """Median wall-clock seconds of the timed runs."""
        return float(statistics.median(self.wall))

    @property
    def cpu_seconds(self) -> float:
        """Median process CPU seconds (summed over threads) of the timed runs."""
        return float(statistics.median(self.cpu))


def measure_runs(fn: Callable[[], Any], device: torch.device, repeat: int, warmup: bool) -> Measurement:
    """Time ``repeat`` calls of ``fn``, read the peak memory, and count the FLOPs of one call.

    With ``warmup``: one untimed plain call, ``repeat`` timed calls, the memory peak, then one more
    call under ``FlopCounterMode`` (its dispatch bookkeeping holds about 0.1 GB more than the plain
    network, so it is kept out of the peak). Without it (the largest workloads, run once): the first
    timed call is the FLOP-counted one, within the peak, and ``repeat - 1`` plain calls follow.
    """
    if warmup:
        fn()
        wall, cpu = time_runs(fn, device, repeat)
        peak, kind = memory_window_peak(device)
        flops, result = count_flops(fn)
        return Measurement(wall, cpu, flops, result, peak, kind)
    counted: dict[str, tuple[int, Any]] = {}

    def counted_call() -> None:
        counted["run"] = count_flops(fn)

    wall, cpu = time_runs(counted_call, device, 1)
    if repeat > 1:
        more_wall, more_cpu = time_runs(fn, device, repeat - 1)
        wall, cpu = wall + more_wall, cpu + more_cpu
    peak, kind = memory_window_peak(device)
    flops, result = counted["run"]
    return Measurement(wall, cpu, flops, result, peak, kind)
