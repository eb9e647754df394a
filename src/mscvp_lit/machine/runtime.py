"""Process-level measurements: wall time and peak memory (CUDA or resident set size)."""

from __future__ import annotations

import contextlib
import resource
from pathlib import Path

import torch


def reset_peak_memory() -> None:
    """Restart the peak-memory counters (CUDA allocator; Linux VmHWM where the kernel allows it)."""
    if torch.cuda.is_available():
        torch.cuda.reset_peak_memory_stats()
    # "5" resets VmHWM on Linux; elsewhere (or not permitted) the peak covers the process lifetime
    with contextlib.suppress(OSError):
        Path("/proc/self/clear_refs").write_text("5")


def peak_memory() -> tuple[int, str]:
    """``(bytes, kind)``: peak CUDA memory allocated when a GPU was used, else the peak RSS."""
    if torch.cuda.is_available() and torch.cuda.max_memory_allocated() > 0:
        return int(torch.cuda.max_memory_allocated()), "cuda"
    status = Path("/proc/self/status")
    if status.is_file():
        for line in status.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024, "rss"
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024, "rss"
