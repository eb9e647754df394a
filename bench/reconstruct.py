"""The own-photos path per view: one depth map as the app's test step makes it, plus its share of fusion.

``python -m mscvp_lit.reconstruct`` runs the app with ``data=mvsnet_folder train=false``: per view the
test step (``MVSModule.evaluate`` under ``torch.inference_mode``, as Lightning's test loop runs it, with
``model.test_num_levels`` and ``model.test_batchnorm``) and, per scan, the test-time callback's fusion
(``ScanFusion.from_config(callbacks.test_export.fusion, ...).fuse``). Both are built here from the same
composed config; the inputs are synthetic (``bench/inputs.py``), the weights random.
"""

from __future__ import annotations

import statistics
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from omegaconf import OmegaConf

from bench.compose import compose_main
from bench.forward import DTYPES, RunOptions, pyramid_network
from bench.inputs import dtu_extrinsics, dtu_intrinsics, dtu_like_batch
from bench.measure import flops_per_second, measure_runs, memory_window_peak, start_memory_window, time_runs
from bench.pointclouds import nearest_sources, plane_depths
from bench.precision import require_native
from bench.stages import NETWORK_STAGES, OUTER_STAGE, StageTimer, timed_stages, top_ops
from mscvp_lit.colmap.scene import NUM_SOURCES
from mscvp_lit.config.compose import instantiate_node
from mscvp_lit.export import ScanFusion, ScanViews
from mscvp_lit.models.network import PyramidMVSNet
from mscvp_lit.types import MVSBatch

MVSNET_FOLDER = ("data=mvsnet_folder",)


@dataclass(frozen=True)
class ReconstructSpec:
    """One view at ``height x width``; fusion of ``fused_views`` views, each against up to ``NUM_SOURCES``
    others (the pair list ``python -m mscvp_lit.colmap`` writes), divided by ``fused_views``."""

    height: int
    width: int
    fused_views: int = NUM_SOURCES + 1
    overrides: tuple[str, ...] = MVSNET_FOLDER


def fusion_scan(fusion_views: int, sources: int, height: int, width: int, seed: int) -> ScanViews:
    """``fusion_views`` mutually consistent depth maps (one plane) with DTU-like cameras, random colours
    and confidences uniform in [0.85, 1] (every pixel passes the ``photos`` preset's 0.6; the ``cvp`` preset's 0.9 keeps about two thirds)."""
    generator = torch.Generator().manual_seed(seed)
    intrinsics = dtu_intrinsics(height, width).expand(fusion_views, 3, 3)
    extrinsics = dtu_extrinsics(fusion_views)
    depths = plane_depths(intrinsics, extrinsics, height, width)
    confidences = 0.85 + 0.15 * torch.rand(depths.shape, generator=generator)
    images = torch.randint(0, 256, (fusion_views, height, width, 3), generator=generator, dtype=torch.uint8)
    return ScanViews(
        scan="bench",
        views=list(range(fusion_views)),
        depths=depths.numpy(),
        confidences=confidences.numpy().astype(np.float32),
        intrinsics=intrinsics.numpy().copy(),
        extrinsics=extrinsics.numpy(),
        images=images.numpy(),
        sources=nearest_sources(extrinsics, sources),
    )


class ScanWalk:
    """Samples as a scan's test loop meets them: sample k holds images k .. k+V-1 (reference first), so
    each new sample brings one image the samples before did not have, as a hand-held sequence whose
    sources are the neighbouring frames does. Cameras and depth range are ``first``'s throughout."""

    def __init__(self, first: MVSBatch) -> None:
        self.first = first
        self.views = first["images"].shape[1]
        self.count = 0
        self._images: dict[int, torch.Tensor] = {}

    def _image(self, k: int) -> torch.Tensor:
        if k not in self._images:
            generator = torch.Generator().manual_seed(10_000 + k)
            image = torch.rand(self.first["images"].shape[2:], generator=generator)
            self._images[k] = image.to(self.first["images"].device)
        return self._images[k]

    def next_sample(self) -> MVSBatch:
        """The next sample ([1, V, 3, H, W] images; the other entries ``first``'s)."""
        images = torch.stack([self._image(self.count + v) for v in range(self.views)]).unsqueeze(0)
        self._images.pop(self.count - 1, None)
        self.count += 1
        return {**self.first, "images": images}  # type: ignore[typeddict-item]

    @staticmethod
    def cache_counts(net: PyramidMVSNet) -> dict[str, Any]:
        """The network's feature cache: its byte budget and the images it served and computed."""
        cache = net.feature_cache
        if cache is None:
            return {"max_bytes": None}
        return {"max_bytes": cache.max_bytes, "hits": cache.hits, "misses": cache.misses}


def run_reconstruct_view(spec: ReconstructSpec, options: RunOptions) -> dict[str, Any]:
    """Seconds per view of the test step plus fusion / ``fused_views``; with ``options.profile`` also
    the per-stage split (:mod:`bench.stages`) of more runs after the timed ones, and the top operators.
    An inference dtype of bf16 (an override) on a device that emulates it raises ``RecordSkipped``."""
    device = torch.device(options.device)
    torch.manual_seed(options.seed)
    cfg = compose_main(spec.overrides)
    module = instantiate_node(cfg, "model").to(device).eval()
    net = pyramid_network(module.net)
    dtype = net.execution.inference_dtype or "float32"
    require_native(DTYPES[dtype], device)
    views = int(cfg.data.test_views)
    walk = ScanWalk(
        dtu_like_batch(spec.height, spec.width, views, batch_size=1, seed=options.seed, device=device)
    )
    export = cfg.callbacks.test_export
    overrides = OmegaConf.to_container(export.fusion_overrides) if export.fusion_overrides else None
    fusion = ScanFusion.from_config(str(export.fusion), overrides)  # type: ignore[arg-type]
    sources = min(NUM_SOURCES, spec.fused_views - 1)
    scan = fusion_scan(spec.fused_views, sources, spec.height, spec.width, options.seed)

    def depth_map() -> torch.Tensor:
        with torch.inference_mode():
            return module.evaluate(walk.next_sample(), num_levels=module.test_num_levels)["depth"]

    def fuse() -> int:
        return len(fusion.fuse(scan, device)[0])

    baseline = start_memory_window(device)
    network = measure_runs(depth_map, device, options.repeat, warmup=True)
    points = fuse()  # warm-up
    fusion_wall, fusion_cpu = time_runs(fuse, device, options.repeat)
    peak, peak_kind = memory_window_peak(device)
    share = [s / spec.fused_views for s in fusion_wall]
    share_cpu = [s / spec.fused_views for s in fusion_cpu]
    wall = [a + b for a, b in zip(network.wall, share)]
    cpu = [a + b for a, b in zip(network.cpu, share_cpu)]
    seconds = float(statistics.median(wall))
    record: dict[str, Any] = {
        "seconds": seconds,
        "seconds_runs": wall,
        "cpu_seconds": float(statistics.median(cpu)),
        "cpu_seconds_runs": cpu,
        "peak_mem_bytes": peak,
        "peak_mem_kind": peak_kind,
        "baseline_mem_bytes": baseline,
        "flops": network.flops,
        "flops_per_s": flops_per_second(network.flops, seconds),
        "dtype": dtype,
        "height": spec.height,
        "width": spec.width,
        "views": views,
        "levels": module.test_num_levels,
        "network": " ".join(["model/net=mscvp", *spec.overrides]),
        "batchnorm": module.test_batchnorm,
        "memory_format": "channels_last" if net.execution.channels_last(device) else "contiguous",
        "epipolar_pixel_interval": float(cfg.epipolar_pixel_interval),
        "fusion_preset": fusion.preset,
        "fusion_settings": fusion.settings.as_kwargs(),
        "fused_views": spec.fused_views,
        "sources_per_view": sources,
        "points": points,
        "feature_cache": walk.cache_counts(net),
        "per_stage": {
            "network": {
                "seconds": network.seconds,
                "cpu_seconds": network.cpu_seconds,
                "flops": network.flops,
                "flops_per_s": flops_per_second(network.flops, network.seconds),
            },
            "fusion_share": {
                "seconds": float(statistics.median(share)),
                "cpu_seconds": float(statistics.median(share_cpu)),
                "fusion_seconds": float(statistics.median(fusion_wall)),
            },
        },
        "unit": f"seconds per view: its depth map plus 1/{spec.fused_views} of fusing {spec.fused_views} views",
    }
    if options.profile:
        record["profile"] = stage_profile(net, depth_map, fuse, spec.fused_views, options.repeat)
    return record


def stage_profile(
    net: PyramidMVSNet, depth_map: Callable[[], Any], fuse: Callable[[], Any], fused_views: int, runs: int
) -> dict[str, Any]:
    """Exclusive wall and CPU seconds per stage and view (mean of ``runs`` profiled runs; fusion divided
    by ``fused_views``), their shares, the same per pyramid level (coarsest first), and the top
    operators of one more depth map."""
    timer = StageTimer()
    for _ in range(runs):
        with timed_stages(net, timer), timer.region(OUTER_STAGE):
            depth_map()
        with timer.region("fusion"):
            fuse()
    per_view = {label: 1.0 / runs for label in NETWORK_STAGES} | {"fusion": 1.0 / (runs * fused_views)}
    wall = {label: timer.totals.get(label, 0.0) * f for label, f in per_view.items()}
    cpu = {label: timer.cpu_totals.get(label, 0.0) * f for label, f in per_view.items()}
    whole, whole_cpu = sum(wall.values()), sum(cpu.values())
    return {
        "runs": runs,
        "seconds": whole,
        "cpu_seconds": whole_cpu,
        "stages": {
            label: {
                "seconds": wall[label],
                "share": wall[label] / whole,
                "cpu_seconds": cpu[label],
                "cpu_share": cpu[label] / whole_cpu,
            }
            for label in per_view
        },
        "levels": [
            {
                "seconds": {label: s / runs for label, s in timer.by_level[level].items()},
                "cpu_seconds": {label: s / runs for label, s in timer.cpu_by_level[level].items()},
            }
            for level in sorted(timer.by_level)
        ],
        "fusion_seconds": timer.totals["fusion"] / runs,
        "top_ops": top_ops(depth_map),
    }
