"""Whether bfloat16 runs natively where the benchmark runs: bf16 work is skipped where it is emulated.

Emulated bf16 (a CPU without AVX512-BF16 / AMX, or oneDNN capped below them by ``ONEDNN_MAX_CPU_ISA``)
converts to float32 and back around every layer: the 4096^3 bf16 matmul alone ran over 11 minutes on
one thread of such a CPU. What is skipped says why in ``results.json`` (bench/README.md, "Schema").
"""

from __future__ import annotations

import os

import torch

from mscvp_lit.machine import hardware

# the start of every reason below: what a reader (or a test) can search for
EMULATED_BF16 = "bf16 emulated on this"


def bf16_emulation(device: str | torch.device) -> str | None:
    """Why bf16 is emulated on ``device`` (a reason to skip bf16 work), or None where it is native."""
    device = torch.device(device)
    if device.type == "cuda":
        if torch.cuda.is_available() and not torch.cuda.is_bf16_supported(including_emulation=False):
            return f"{EMULATED_BF16} GPU (compute capability < 8.0)"
        return None
    if hardware.cpu_has_native_bf16():
        return None
    isa = os.environ.get("ONEDNN_MAX_CPU_ISA")
    if isa and hardware.cpu_has_native_bf16(onednn_isa=""):
        why = f"ONEDNN_MAX_CPU_ISA={isa} caps oneDNN below AVX512_CORE_BF16"
    else:
        why = "no " + " / ".join(hardware.BF16_CPU_FLAGS) + " in /proc/cpuinfo"
    return f"{EMULATED_BF16} CPU ({why}; {hardware.EMULATED_BF16_SLOWDOWN} slower than float32)"


class RecordSkipped(Exception):
    """Raised by a record that does not run here; the worker writes it as ``status: "skipped"``."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def require_native(dtype: torch.dtype, device: str | torch.device) -> None:
    """Raise :class:`RecordSkipped` for bf16 work on a device that emulates bf16."""
    if dtype == torch.bfloat16:
        reason = bf16_emulation(device)
        if reason:
            raise RecordSkipped(reason)


def skipped_variant(reason: str) -> dict[str, str]:
    """A variant that was not measured: its ``variants`` entry holds only the reason."""
    return {"skipped": reason}
