"""Test-time benchmarks: depth-map fusion at DTU resolution and the DTU point-cloud metrics."""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import Tensor

from bench.forward import RunOptions
from bench.inputs import SCENE_DISTANCE, dtu_extrinsics, dtu_intrinsics
from bench.measure import memory_window_peak, start_memory_window, synchronize


@dataclass(frozen=True)
class FusionSpec:
    """Fusion workload: ``views`` depth maps of ``height x width``, each checked against ``sources`` views."""

    height: int
    width: int
    views: int
    sources: int
    preset: str = "mvsnet"


@dataclass(frozen=True)
class EvalSpec:
    """DTU-metric workload: ``points`` reconstructed points and ``stl_points`` reference points."""

    points: int
    stl_points: int
    thin: float = 0.2


def plane_depths(intrinsics: Tensor, extrinsics: Tensor, height: int, width: int) -> Tensor:
    """[V,H,W] exact depth maps of one world plane (seen by every camera) for cameras [V,3,3], [V,4,4].

    The plane passes through the point ``SCENE_DISTANCE`` in front of the first camera, facing it, so
    the depth maps are mutually consistent and fusion keeps most pixels (a realistic workload).
    """
    k = intrinsics.double()
    e = extrinsics.double()
    normal = e[0, 2, :3]  # the first camera's viewing direction in world coordinates
    center0 = -e[0, :3, :3].T @ e[0, :3, 3]
    offset = normal @ (center0 + SCENE_DISTANCE * normal)
    ys, xs = torch.meshgrid(
        torch.arange(height, dtype=torch.float64), torch.arange(width, dtype=torch.float64), indexing="ij"
    )
    pixels = torch.stack([xs, ys, torch.ones_like(xs)], dim=-1).reshape(-1, 3)  # [HW,3]
    depths = []
    for view in range(k.shape[0]):
        rotation, translation = e[view, :3, :3], e[view, :3, 3]
        center = -rotation.T @ translation
        rays = torch.linalg.solve(k[view], pixels.T).T @ rotation  # world directions with camera z = 1
        depth = (offset - normal @ center) / (rays @ normal)
        depths.append(depth.reshape(height, width))
    return torch.stack(depths).float()


def nearest_sources(extrinsics: Tensor, count: int) -> list[list[int]]:
    """Per view, the ``count`` other views with the closest camera centres (a pair.txt stand-in)."""
    rotation, translation = extrinsics[:, :3, :3].double(), extrinsics[:, :3, 3].double()
    centers = -(rotation.transpose(1, 2) @ translation.unsqueeze(-1)).squeeze(-1)
    distances = torch.cdist(centers, centers)
    distances.fill_diagonal_(float("inf"))
    return distances.argsort(dim=1)[:, :count].tolist()


def run_fusion(spec: FusionSpec, options: RunOptions) -> dict[str, Any]:
    """Fuse ``spec.views`` consistent depth maps once (no warm-up); throughput in views per second."""
    from mscvp_lit.fusion import fuse

    if not 1 <= spec.sources < spec.views:
        raise ValueError(f"fusion needs 1 <= sources < views, got sources={spec.sources}, views={spec.views}")
    device = torch.device(options.device)
    generator = torch.Generator().manual_seed(options.seed)
    intrinsics = dtu_intrinsics(spec.height, spec.width).expand(spec.views, 3, 3).float()
    extrinsics = dtu_extrinsics(spec.views)
    depths = plane_depths(intrinsics, extrinsics, spec.height, spec.width)
    confidences = 0.85 + 0.15 * torch.rand(depths.shape, generator=generator)
    images = torch.randint(
        0, 256, (spec.views, spec.height, spec.width, 3), generator=generator, dtype=torch.uint8
    )
    pairs = nearest_sources(extrinsics, spec.sources)
    inputs = [t.to(device) for t in (depths, confidences, intrinsics, extrinsics.float(), images)]
    baseline = start_memory_window(device)
    synchronize(device)
    start, start_cpu = time.perf_counter(), time.process_time()
    points, _colors = fuse(
        inputs[0],
        inputs[1],
        inputs[2],
        inputs[3],
        pairs,
        inputs[4],
        preset=spec.preset,
    )
    synchronize(device)
    seconds, cpu_seconds = time.perf_counter() - start, time.process_time() - start_cpu
    peak, peak_kind = memory_window_peak(device)
    return {
        "seconds": seconds,
        "seconds_runs": [seconds],
        "cpu_seconds": cpu_seconds,
        "peak_mem_bytes": peak,
        "peak_mem_kind": peak_kind,
        "baseline_mem_bytes": baseline,
        "flops": None,
        "dtype": "float32",
        "height": spec.height,
        "width": spec.width,
        "views": spec.views,
        "sources_per_view": spec.sources,
        "preset": spec.preset,
        "points": int(points.shape[0]),
        "throughput": spec.views / seconds,
        "throughput_unit": "views/s",
        "unit": f"seconds to fuse {spec.views} views",
    }


def synthetic_scan(points: int, stl_points: int, seed: int) -> tuple[np.ndarray, np.ndarray, Any, np.ndarray]:
    """A DTU-sized synthetic scene: a wavy 300 x 300 mm surface sampled twice.

    Returns (reconstruction [N,3] with 0.3 mm noise, reference [M,3], observation mask, plane [4]).
    """
    from mscvp_lit.evaluation.dtu_io import ObservationMask

    rng = np.random.default_rng(seed)

    def surface(n: int) -> np.ndarray:
        xy = rng.uniform(-150.0, 150.0, size=(n, 2))
        z = 600.0 + 30.0 * np.sin(xy[:, 0] / 40.0) * np.cos(xy[:, 1] / 55.0)
        return np.column_stack([xy, z])

    reference = surface(stl_points)
    reconstruction = surface(points) + rng.normal(0.0, 0.3, size=(points, 3))
    res = 4.0
    bb = np.array([[-160.0, -160.0, 560.0], [160.0, 160.0, 640.0]])
    shape = tuple(int(np.round((bb[1, i] - bb[0, i]) / res)) + 1 for i in range(3))
    mask = np.ones(shape, dtype=bool)
    mask[: shape[0] // 8] = False  # part of the volume is unobserved, as in DTU
    plane = np.array([0.0, 0.0, -1.0, 700.0])  # everything with z < 700 is "above the table"
    return reconstruction, reference, ObservationMask(mask=mask, bb=bb, res=res), plane


def run_dtu_eval(spec: EvalSpec, options: RunOptions) -> dict[str, Any]:
    """Time ``mscvp_lit.evaluation.dtu.evaluate`` on a synthetic scan of the given size (one run)."""
    from mscvp_lit.evaluation.dtu import evaluate

    reconstruction, reference, obs_mask, plane = synthetic_scan(spec.points, spec.stl_points, options.seed)
    device = torch.device("cpu")
    baseline = start_memory_window(device)
    seconds, cpu_seconds = [], []
    result: dict[str, float] = {}
    for _ in range(options.repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        result = evaluate(reconstruction, reference, obs_mask, plane, thin=spec.thin, seed=options.seed)
        seconds.append(time.perf_counter() - start)
        cpu_seconds.append(time.process_time() - start_cpu)
    peak, peak_kind = memory_window_peak(device)
    median = float(statistics.median(seconds))
    return {
        "seconds": median,
        "seconds_runs": seconds,
        "cpu_seconds": float(statistics.median(cpu_seconds)),
        "peak_mem_bytes": peak,
        "peak_mem_kind": peak_kind,
        "baseline_mem_bytes": baseline,
        "flops": None,
        "device": "cpu",
        "dtype": "float64",
        "points": spec.points,
        "stl_points": spec.stl_points,
        "thin": spec.thin,
        "metrics": {k: float(v) for k, v in result.items()},
        "throughput": (spec.points + spec.stl_points) / median,
        "throughput_unit": "points/s",
        "unit": "seconds per evaluated scan",
    }
