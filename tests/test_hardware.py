"""Native bf16 detection and the warning where bf16 would be emulated."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest

from mscvp_lit.machine import hardware


def _cpuinfo(tmp_path: Path, flags: str) -> Path:
    path = tmp_path / "cpuinfo"
    path.write_text(f"processor\t: 0\nvendor_id\t: AuthenticAMD\nflags\t\t: {flags}\n\nprocessor\t: 1\n")
    return path


def test_cpu_flags_reads_the_first_processor(tmp_path: Path) -> None:
    flags = hardware.cpu_flags(_cpuinfo(tmp_path, "fpu sse2 avx2 fma"))
    assert flags == frozenset({"fpu", "sse2", "avx2", "fma"})
    assert hardware.cpu_flags(tmp_path / "missing") == frozenset()


@pytest.mark.parametrize(
    ("flags", "isa", "native"),
    [
        ({"avx2", "fma"}, "", False),  # AMD Zen 2/3, older Intel
        ({"avx2", "avx512f"}, "", False),  # AVX-512 without bf16 (e.g. Skylake-SP)
        ({"avx512f", "avx512_bf16"}, "", True),  # Cooper Lake, AMD Zen 4
        ({"avx512f", "avx512_bf16", "amx_bf16"}, "", True),  # Sapphire Rapids and later
        ({"avx512f", "avx512_bf16", "amx_bf16"}, "AVX2", False),  # oneDNN capped below bf16
        ({"avx512f", "avx512_bf16", "amx_bf16"}, "avx512_core_amx", True),
    ],
)
def test_cpu_has_native_bf16(flags: set[str], isa: str, native: bool) -> None:
    assert hardware.cpu_has_native_bf16(frozenset(flags), onednn_isa=isa) is native


def test_uses_bfloat16() -> None:
    assert hardware.uses_bfloat16("bf16-mixed", None)
    assert hardware.uses_bfloat16("32", "bfloat16")
    assert not hardware.uses_bfloat16("32", None)
    assert not hardware.uses_bfloat16("16-mixed", "float16")


def test_warns_once_on_a_cpu_that_emulates_bf16(monkeypatch, caplog) -> None:
    monkeypatch.setattr(hardware, "cpu_has_native_bf16", lambda: False)
    hardware._warn_once.cache_clear()
    with caplog.at_level(logging.WARNING, logger="mscvp_lit.machine.hardware"):
        assert hardware.warn_if_bf16_emulated("bf16-mixed", None, "cpu")
        assert hardware.warn_if_bf16_emulated("bf16-mixed", None, "cpu")
        assert not hardware.warn_if_bf16_emulated("32", None, "cpu")
    warnings = [r for r in caplog.records if "emulated" in r.getMessage()]
    assert len(warnings) == 1
    assert hardware.EMULATED_BF16_SLOWDOWN in warnings[0].getMessage()
    assert "trainer.precision=32" in warnings[0].getMessage()


def test_no_warning_where_bf16_is_native(monkeypatch, caplog) -> None:
    monkeypatch.setattr(hardware, "cpu_has_native_bf16", lambda: True)
    hardware._warn_once.cache_clear()
    with caplog.at_level(logging.WARNING, logger="mscvp_lit.machine.hardware"):
        assert not hardware.warn_if_bf16_emulated("bf16-mixed", "bfloat16", "cpu")
    assert not caplog.records
