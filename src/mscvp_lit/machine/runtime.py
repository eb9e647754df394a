"""Process-level measurements: wall time and peak memory (CUDA or resident set size).

torch is not imported here: a process that never imported it used no GPU, and a refused command (a bad
setting) answers without the second or two that importing torch takes."""

from __future__ import annotations

import contextlib
import resource
import sys
from pathlib import Path
from types import ModuleType


def _cuda_torch() -> ModuleType | None:
    """The imported torch where it has CUDA, else None (without importing torch)."""
    torch = sys.modules.get("torch")
    return torch if torch is not None and torch.cuda.is_available() else None


def reset_peak_memory() -> None:
    """Restart the peak-memory counters (CUDA allocator; Linux VmHWM where the kernel allows it)."""
    torch = _cuda_torch()
    if torch is not None:
        torch.cuda.reset_peak_memory_stats()
    # "5" resets VmHWM on Linux; elsewhere (or not permitted) the peak covers the process lifetime
    with contextlib.suppress(OSError):
        Path("/proc/self/clear_refs").write_text("5")


def peak_memory() -> tuple[int, str]:
    """``(bytes, kind)``: peak CUDA memory allocated when a GPU was used, else the peak RSS."""
    torch = _cuda_torch()
    if torch is not None and torch.cuda.max_memory_allocated() > 0:
        return int(torch.cuda.max_memory_allocated()), "cuda"
    status = Path("/proc/self/status")
    if status.is_file():
        for line in status.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024, "rss"
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024, "rss"
