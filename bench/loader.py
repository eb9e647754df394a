"""Data-loading benchmark: DTU-training-style samples from the app's data config, with worker processes."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import hydra
import torch

from bench.compose import compose_main
from bench.forward import RunOptions
from bench.measure import memory_window_peak, start_memory_window


@dataclass(frozen=True)
class LoaderSpec:
    """Loading workload: training samples of ``height x width`` through ``workers`` DataLoader workers."""

    height: int
    width: int
    workers: int
    batches: int = 24
    data_config: str = "synthetic"


def loader_overrides(spec: LoaderSpec) -> list[str]:
    """Overrides of the app config: the data config, its workers and the training resize.

    As in DTU training (CVP-MVSNet's 160x128 set, MSCVP-MVSNet's 320x256), the generated images are
    upsampled to ``height x width`` (nearest) with K scaled; the batch size stays the config's.
    """
    return [
        f"data={spec.data_config}",
        f"data.num_workers={spec.workers}",
        f"data.train_resize=[{spec.height},{spec.width}]",
    ]


def run_loader(spec: LoaderSpec, options: RunOptions) -> dict[str, Any]:
    """Samples per second of the training DataLoader, after its first batch (worker start-up excluded)."""
    cfg = compose_main(loader_overrides(spec))
    datamodule = hydra.utils.instantiate(cfg.data)
    datamodule.prepare_data()
    datamodule.setup("fit")
    baseline = start_memory_window(torch.device("cpu"))
    iterator = iter(datamodule.train_dataloader())
    start = time.perf_counter()
    first = next(iterator)
    startup = time.perf_counter() - start
    samples = 0
    start = time.perf_counter()
    for _ in range(spec.batches):
        try:
            batch = next(iterator)
        except StopIteration:
            break
        samples += int(batch["images"].shape[0])
    seconds = time.perf_counter() - start
    peak, peak_kind = memory_window_peak(torch.device("cpu"))
    if samples == 0:
        raise RuntimeError(f"the {spec.data_config} training loader yielded only one batch; nothing to time")
    return {
        "seconds": seconds / samples,
        "seconds_runs": [seconds],
        "peak_mem_bytes": peak,
        "peak_mem_kind": peak_kind,
        "baseline_mem_bytes": baseline,
        "flops": None,
        "device": "cpu",
        "dtype": str(first["images"].dtype).removeprefix("torch."),
        "height": int(first["images"].shape[-2]),
        "width": int(first["images"].shape[-1]),
        "views": int(first["images"].shape[1]),
        "workers": spec.workers,
        "samples": samples,
        "batch_size": int(first["images"].shape[0]),
        "first_batch_seconds": startup,
        "throughput": samples / seconds,
        "throughput_unit": "samples/s",
        "unit": "seconds per training sample (after the first batch)",
        "data": spec.data_config,
    }
