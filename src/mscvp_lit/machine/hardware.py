"""What the machine's processors can do natively, and a warning where a chosen precision is emulated.

bfloat16 is fast on a CPU only with bf16 instructions (AVX512-BF16 or AMX, e.g. Intel Xeon 4th gen and
later, AMD Zen 4 and later); elsewhere (AVX2-only CPUs, older AVX-512 ones) oneDNN converts to float32
and back around every layer, and ``trainer.precision=bf16-mixed`` or
``model.net.execution.inference_dtype=bfloat16`` run several times slower than float32 (README "Set-up":
measured slowdown). On a GPU, ``torch.cuda.is_bf16_supported()`` decides (Ampere and later).
"""

from __future__ import annotations

import functools
import logging
import os
from pathlib import Path

log = logging.getLogger(__name__)

# instruction-set flags of /proc/cpuinfo that give native bfloat16 arithmetic
BF16_CPU_FLAGS = ("avx512_bf16", "amx_bf16")
# measured: one training step of the default network at 160x128 (3 views), one thread, on an Intel Xeon
# with its kernels capped at AVX2: bf16 autocast 141-146 s against 4.1-4.3 s in float32 (README "Set-up")
EMULATED_BF16_SLOWDOWN = "about 30x"
# ONEDNN_MAX_CPU_ISA values that still allow oneDNN's bf16 kernels
_BF16_ISAS = (
    "AVX512_CORE_BF16",
    "AVX512_CORE_FP16",
    "AVX512_CORE_AMX",
    "AVX10_1_512_AMX",
    "AVX10_1_512",
    "ALL",
    "DEFAULT",
)


def cpu_flags(cpuinfo: Path = Path("/proc/cpuinfo")) -> frozenset[str]:
    """The first processor's feature flags (empty where the file is not there, e.g. macOS)."""
    try:
        text = cpuinfo.read_text()
    except OSError:
        return frozenset()
    for line in text.splitlines():
        if line.startswith(("flags", "Features")):
            return frozenset(line.split(":", 1)[1].split())
    return frozenset()


def cpu_has_native_bf16(flags: frozenset[str] | None = None, onednn_isa: str | None = None) -> bool:
    """Whether bfloat16 layers run natively on this CPU.

    Args:
        flags: the CPU's feature flags (default: :func:`cpu_flags`).
        onednn_isa: oneDNN's instruction-set cap (default: the ``ONEDNN_MAX_CPU_ISA`` environment
            variable); a cap below AVX512_CORE_BF16 turns bf16 into emulation even on a capable CPU.
    """
    flags = cpu_flags() if flags is None else flags
    isa = os.environ.get("ONEDNN_MAX_CPU_ISA") if onednn_isa is None else onednn_isa
    if isa and isa.upper() not in _BF16_ISAS:
        return False
    return any(flag in flags for flag in BF16_CPU_FLAGS)


def uses_bfloat16(precision: object, inference_dtype: object) -> bool:
    """Whether a trainer precision (``"bf16-mixed"``, ``"bf16-true"``, ...) or an inference dtype is bf16."""
    return "bf16" in str(precision or "") or str(inference_dtype or "") == "bfloat16"


@functools.cache
def _warn_once(message: str) -> None:
    log.warning(message)


def warn_if_bf16_emulated(precision: object, inference_dtype: object, accelerator: object) -> bool:
    """Warn once when bf16 is chosen on a processor that emulates it; returns whether it warned.

    Args:
        precision: ``trainer.precision``; inference_dtype: ``model.net.execution.inference_dtype``;
        accelerator: ``trainer.accelerator`` ("cpu", "gpu", "cuda" or "auto").
    """
    if not uses_bfloat16(precision, inference_dtype):
        return False
    import torch  # here, not above: the app imports this module before it knows it needs torch

    on_gpu = str(accelerator) in ("gpu", "cuda") or (str(accelerator) == "auto" and torch.cuda.is_available())
    if on_gpu:
        if torch.cuda.is_available() and not torch.cuda.is_bf16_supported():
            _warn_once(
                "bfloat16 was chosen (trainer.precision / model.net.execution.inference_dtype) but this GPU "
                "has no native bf16 (compute capability < 8.0): it is emulated and slower; use 16-mixed or 32"
            )
            return True
        return False
    if cpu_has_native_bf16():
        return False
    _warn_once(
        "bfloat16 was chosen (trainer.precision / model.net.execution.inference_dtype) but this CPU has no "
        f"bf16 instructions (AVX512-BF16 / AMX): it is emulated, {EMULATED_BF16_SLOWDOWN} slower than float32 "
        "here; use trainer.precision=32 and inference_dtype=null on this machine"
    )
    return True
