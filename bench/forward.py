"""Inference benchmarks: one reference view through the network, timed, FLOP-counted, per stage."""

from __future__ import annotations

import contextlib
import copy
import dataclasses
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor, nn

from bench.inputs import dtu_like_batch
from bench.measure import (
    autocast_context,
    flops_per_second,
    measure_runs,
    start_memory_window,
)
from bench.precision import bf16_emulation, require_native, skipped_variant
from bench.targets import ForwardTarget, build_target
from mscvp_lit.models.components.features import image_pyramid
from mscvp_lit.models.network import PyramidMVSNet
from mscvp_lit.types import MVSBatch

DTYPES = {"float32": torch.float32, "bfloat16": torch.bfloat16, "float16": torch.float16}


@dataclass(frozen=True)
class ForwardSpec:
    """One inference workload: input size, views (reference included), pyramid levels, mode, dtype."""

    height: int
    width: int
    views: int
    levels: int
    mode: str = "default"
    dtype: str = "float32"
    warmup: bool = True
    compare_to_float32: bool = False
    # extra Hydra overrides of the network config, e.g. ("model.net.execution.memory_format=contiguous",)
    net_overrides: tuple[str, ...] = ()
    # time the feature stage on its own as well (doubles that stage's work)
    per_stage: bool = True


@dataclass(frozen=True)
class RunOptions:
    """Command-line options every record receives."""

    device: str = "cpu"
    repeat: int = 1
    seed: int = 0
    # records that can (``reconstruct_view_*``) add a per-stage profile from more runs after the timed ones
    profile: bool = False


def feature_stage(
    feature: nn.Module,
    batch: MVSBatch,
    levels: int,
    device: torch.device,
    dtype: torch.dtype,
    repeat: int,
    warmup: bool,
    channels_last: bool = False,
    batched: bool = False,
) -> dict[str, Any]:
    """Time and count the feature extractor alone on the network's inputs: every view, every pyramid level.

    Views are processed one at a time (the stage's memory stays that of one view), or all at once with
    ``batched``. With ``channels_last`` the images are NHWC in memory (pair it with an NHWC copy of
    ``feature``). ``peak_mem_bytes`` is the peak while this stage ran.
    """
    images = batch["images"].flatten(0, 1)  # [B*V, 3, H, W]
    pyramid = image_pyramid(images, levels)
    if channels_last:
        pyramid = [level.contiguous(memory_format=torch.channels_last) for level in pyramid]
    chunks = [[level] if batched else list(level.split(1)) for level in pyramid]

    def run() -> None:
        with torch.no_grad(), autocast_context(device, dtype):
            for level_chunks in chunks:
                for chunk in level_chunks:
                    feature(chunk)

    stage = measure_stage(run, device, repeat, warmup)
    stage["views_per_call"] = images.shape[0] if batched else 1
    return stage


def measure_stage(run: Callable[[], Any], device: torch.device, repeat: int, warmup: bool) -> dict[str, Any]:
    """Seconds, CPU seconds, FLOPs, FLOP/s and the peak memory of ``run`` (one stage of a forward)."""
    start_memory_window(device)
    runs = measure_runs(run, device, repeat, warmup)
    return {
        "seconds": runs.seconds,
        "cpu_seconds": runs.cpu_seconds,
        "flops": runs.flops,
        "flops_per_s": flops_per_second(runs.flops, runs.seconds),
        "peak_mem_bytes": runs.peak_mem_bytes,
    }


# variant -> (dtype, channels_last, all views in one call)
FEATURE_VARIANTS = {
    "fp32_nchw": (torch.float32, False, False),
    "fp32_nchw_batched": (torch.float32, False, True),
    "fp32_channels_last": (torch.float32, True, False),
    "bf16_autocast_nchw": (torch.bfloat16, False, False),
    "bf16_autocast_channels_last": (torch.bfloat16, True, False),
}
# the network's own feature stage (``extract_features``: bands, its memory format), per inference dtype
NETWORK_FEATURE_VARIANTS = {"network_fp32": torch.float32, "network_bf16": torch.bfloat16}


def run_feature_variants(spec: ForwardSpec, options: RunOptions) -> dict[str, Any]:
    """The default network's feature extractor alone on ``spec``'s inputs: fp32 / bf16 autocast, NCHW /
    channels-last, one view per call or all views at once, and the network's own feature stage
    (``network_*``: bands of ``max_feature_pixels``, its memory format, fp32 or bf16 inference dtype).

    ``seconds``, ``flops`` and ``flops_per_s`` are those of fp32 NCHW; ``variants`` holds every variant
    with its own peak memory; ``peak_mem_bytes`` is the largest of them. Where bf16 is emulated the bf16
    variants are skipped (``{"skipped": reason}``).
    """
    device = torch.device(options.device)
    emulated = bf16_emulation(device)
    torch.manual_seed(options.seed)
    target = build_target(spec.mode, spec.views, spec.levels)
    if target.feature is None:
        raise RuntimeError(f"{target.description} has no submodule recognisable as the feature extractor")
    batch = dtu_like_batch(
        spec.height, spec.width, spec.views, batch_size=1, seed=options.seed, device=device
    )
    nchw = target.feature.to(device).eval()
    nhwc = copy.deepcopy(nchw).to(memory_format=torch.channels_last)  # type: ignore[call-overload]
    baseline = start_memory_window(device)
    variants: dict[str, dict[str, Any]] = {}
    for name, (dtype, channels_last, batched) in FEATURE_VARIANTS.items():
        if dtype == torch.bfloat16 and emulated:
            variants[name] = skipped_variant(emulated)
            continue
        module = nhwc if channels_last else nchw
        variants[name] = feature_stage(
            module, batch, spec.levels, device, dtype, options.repeat, spec.warmup, channels_last, batched
        )
    net = pyramid_network(target.module).to(device).eval()
    for name, dtype in NETWORK_FEATURE_VARIANTS.items():
        if dtype == torch.bfloat16 and emulated:
            variants[name] = skipped_variant(emulated)
            continue
        with inference_dtype(net, dtype):
            variants[name] = network_feature_stage(
                net, batch, spec.levels, device, options.repeat, spec.warmup
            )
    peak = max(v["peak_mem_bytes"] for v in variants.values() if "skipped" not in v)
    peak_kind = "cuda" if device.type == "cuda" else "rss"
    fp32 = variants["fp32_nchw"]
    return {
        "seconds": fp32["seconds"],
        "cpu_seconds": fp32["cpu_seconds"],
        "peak_mem_bytes": peak,
        "peak_mem_kind": peak_kind,
        "baseline_mem_bytes": baseline,
        "flops": fp32["flops"],
        "flops_per_s": fp32["flops_per_s"],
        "dtype": "float32",
        "height": spec.height,
        "width": spec.width,
        "views": spec.views,
        "levels": spec.levels,
        "network": target.description,
        "variants": variants,
        "unit": "seconds of the feature extractor per reference view (all views, all levels)",
    }


def pyramid_network(module: nn.Module) -> PyramidMVSNet:
    """The ``PyramidMVSNet`` a benchmarked module is or wraps (``compat.OfficialModel`` wraps one)."""
    for candidate in module.modules():
        if isinstance(candidate, PyramidMVSNet):
            return candidate
    raise RuntimeError(f"{type(module).__name__} contains no PyramidMVSNet")


DTYPE_NAMES = {torch.float32: None, torch.bfloat16: "bfloat16", torch.float16: "float16"}


@contextlib.contextmanager
def inference_dtype(net: PyramidMVSNet, dtype: torch.dtype) -> Iterator[None]:
    """Run ``net`` with execution settings whose ``inference_dtype`` is ``dtype`` (float32: none)."""
    saved = net.execution
    net.execution = dataclasses.replace(saved, inference_dtype=DTYPE_NAMES[dtype])
    try:
        yield
    finally:
        net.execution = saved


def network_feature_stage(
    net: PyramidMVSNet, batch: MVSBatch, levels: int, device: torch.device, repeat: int, warmup: bool
) -> dict[str, Any]:
    """Time and count ``net.extract_features`` alone: the forward's feature stage as it runs there (all
    views, every level, in bands, in the network's memory format and inference dtype)."""
    images = batch["images"].flatten(0, 1)

    def run() -> None:
        with torch.no_grad():
            net.extract_features(images, levels)

    return measure_stage(run, device, repeat, warmup)


def run_forward(spec: ForwardSpec, options: RunOptions) -> dict[str, Any]:
    """Measure ``spec`` and return the record fields (without the name).

    A reduced ``dtype`` runs through the network's own ``inference_dtype`` option (autocast around the
    learned layers, geometry and softmax in float32), as ``model.net.inference_dtype`` would. bf16 on a
    device that emulates it raises :class:`~bench.precision.RecordSkipped`.
    """
    device = torch.device(options.device)
    dtype = DTYPES[spec.dtype]
    require_native(dtype, device)
    torch.manual_seed(options.seed)
    target: ForwardTarget = build_target(spec.mode, spec.views, spec.levels, spec.net_overrides)
    module = target.module.to(device).eval()
    net = pyramid_network(module)
    batch = dtu_like_batch(
        spec.height, spec.width, spec.views, batch_size=1, seed=options.seed, device=device
    )

    def forward() -> Tensor:
        with torch.no_grad():
            return target.depth(batch, spec.levels)

    baseline = start_memory_window(device)
    with inference_dtype(net, dtype):
        runs = measure_runs(forward, device, options.repeat, spec.warmup)
    flops, depth = runs.flops, runs.result
    peak, peak_kind = runs.peak_mem_bytes, runs.peak_mem_kind
    record: dict[str, Any] = {
        "seconds": runs.seconds,
        "seconds_runs": runs.wall,
        "cpu_seconds": runs.cpu_seconds,
        "cpu_seconds_runs": runs.cpu,
        "peak_mem_bytes": peak,
        "peak_mem_kind": peak_kind,
        "baseline_mem_bytes": baseline,
        "flops": flops,
        "flops_per_s": flops_per_second(flops, runs.seconds),
        "dtype": spec.dtype,
        "height": spec.height,
        "width": spec.width,
        "views": spec.views,
        "levels": spec.levels,
        "mode": spec.mode,
        "network": target.description,
        "net_overrides": list(spec.net_overrides),
        "memory_format": "channels_last" if net.execution.channels_last(device) else "contiguous",
        "batchnorm": target.batchnorm,
        "inference_dtype": spec.dtype,
        "warmup": spec.warmup,
        "unit": "seconds per reference view",
    }
    if spec.per_stage:
        with inference_dtype(net, dtype):
            stage = network_feature_stage(net, batch, spec.levels, device, options.repeat, spec.warmup)
        rest_seconds = max(record["seconds"] - stage["seconds"], 0.0)
        rest_flops = None if flops is None else flops - stage["flops"]
        record["per_stage"] = {
            "feature": stage,
            "rest": {
                "seconds": rest_seconds,
                "cpu_seconds": max(record["cpu_seconds"] - stage["cpu_seconds"], 0.0),
                "flops": rest_flops,
                "flops_per_s": flops_per_second(rest_flops, rest_seconds),
            },
        }
    if spec.compare_to_float32 and dtype != torch.float32:
        with inference_dtype(net, torch.float32):
            record.update(_deviation_from_float32(target, batch, spec.levels, depth))
    return record


def _deviation_from_float32(
    target: ForwardTarget, batch: MVSBatch, levels: int, depth: Tensor | None
) -> dict[str, float]:
    """Median / p90 / max |depth - depth_fp32| in mm of a reduced-precision run against float32."""
    with torch.no_grad():
        reference = target.depth(batch, levels).float()
    if depth is None:
        raise RuntimeError("no reduced-precision depth kept to compare with float32")
    diff = (depth.float() - reference).abs().flatten()
    diff = diff[torch.isfinite(diff)]
    return {
        "depth_dev_vs_fp32_mm_median": float(diff.median()),
        "depth_dev_vs_fp32_mm_p90": float(diff.quantile(0.9)) if diff.numel() <= 16_000_000 else float("nan"),
        "depth_dev_vs_fp32_mm_max": float(diff.max()),
    }
