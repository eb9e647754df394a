"""Keeping geometry out of reduced-precision autocast regions."""

from __future__ import annotations

import contextlib

import torch


def full_precision(device: torch.device) -> contextlib.AbstractContextManager[None]:
    """Disable autocast (e.g. a bf16-mixed trainer's) for geometry that needs float32 or float64.

    Under CPU or CUDA autocast, matmuls run in bf16/fp16 even on float32 inputs: projecting pixel
    coordinates of ~1000 that way would misplace samples by pixels.
    """
    return torch.autocast(device.type, enabled=False)
