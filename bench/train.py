"""Training-step benchmark: forward, the configured loss, backward and the optimiser step."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import hydra
import torch

from bench.compose import compose_main
from bench.forward import DTYPES, RunOptions
from bench.inputs import dtu_like_batch
from bench.measure import (
    autocast_context,
    flops_per_second,
    measure_runs,
    start_memory_window,
)
from bench.precision import require_native
from mscvp_lit.models.batch_forward import forward_batch


@dataclass(frozen=True)
class TrainSpec:
    """One training workload: input size, views (reference included), batch size, dtype."""

    height: int
    width: int
    views: int
    batch_size: int
    dtype: str = "float32"
    overrides: tuple[str, ...] = ()


def run_train_step(spec: TrainSpec, options: RunOptions) -> dict[str, Any]:
    """Measure one optimisation step of the app's default model (``conf/model/mscvp.yaml``).

    The network, the loss and the optimiser come from the composed config; the network's training
    number of levels is used. ``seconds`` is per reference view (the step time / batch size). bf16 on
    a device that emulates it raises :class:`~bench.precision.RecordSkipped`.
    """
    device = torch.device(options.device)
    dtype = DTYPES[spec.dtype]
    require_native(dtype, device)
    torch.manual_seed(options.seed)
    cfg = compose_main(spec.overrides)
    net = hydra.utils.instantiate(cfg.model.net).to(device).train()
    loss_fn = hydra.utils.instantiate(cfg.model.loss).to(device)
    optimizer = hydra.utils.instantiate(cfg.model.optimizer)(params=net.parameters())
    batch = dtu_like_batch(
        spec.height, spec.width, spec.views, batch_size=spec.batch_size, seed=options.seed, device=device
    )

    def step() -> float:
        optimizer.zero_grad(set_to_none=True)
        with autocast_context(device, dtype):
            output = forward_batch(net, batch)
            terms = loss_fn(output, batch["depth"], batch["mask"])
        terms["total"].backward()
        optimizer.step()
        return float(terms["total"].detach())

    baseline = start_memory_window(device)
    runs = measure_runs(step, device, options.repeat, warmup=True)
    flops, loss = runs.flops, runs.result
    peak, peak_kind = runs.peak_mem_bytes, runs.peak_mem_kind
    step_seconds = runs.seconds
    return {
        "seconds": step_seconds / spec.batch_size,
        "cpu_seconds": runs.cpu_seconds / spec.batch_size,
        "seconds_per_step": step_seconds,
        "seconds_runs": runs.wall,
        "cpu_seconds_runs": runs.cpu,
        "peak_mem_bytes": peak,
        "peak_mem_kind": peak_kind,
        "baseline_mem_bytes": baseline,
        "flops": flops,
        "flops_per_s": flops_per_second(flops, step_seconds),
        "dtype": spec.dtype,
        "height": spec.height,
        "width": spec.width,
        "views": spec.views,
        "batch_size": spec.batch_size,
        "levels": int(cfg.model.net.get("num_levels") or 0) or None,
        "loss": cfg.model.loss._target_,
        "optimizer": cfg.model.optimizer._target_,
        "loss_value": loss,
        "unit": "seconds per reference view (one optimisation step / batch size)",
    }
