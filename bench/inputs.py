"""Synthetic DTU-like inputs for the benchmarks: random images and plausible multi-view cameras."""

from __future__ import annotations

import math

import torch
from torch import Tensor

from mscvp_lit.types import MVSBatch

# DTU evaluation intrinsics at 1600x1184 (the 1600x1200 images cropped to 1184 rows, K unchanged)
DTU_FOCAL = 2892.33
DTU_PRINCIPAL = (823.205, 619.071)
DTU_SIZE = (1184, 1600)
DTU_DEPTH_MIN = 425.0
DTU_DEPTH_MAX = 425.0 + 256 * 2.5
# the scene centre lies this far in front of the reference camera (mm), inside [DTU_DEPTH_MIN, DTU_DEPTH_MAX]
SCENE_DISTANCE = 650.0


def dtu_intrinsics(height: int, width: int) -> Tensor:
    """[3,3] DTU-like K scaled from 1600x1184 to ``height x width`` (rows 0 and 1 scaled separately)."""
    if height < 1 or width < 1:
        raise ValueError(f"image size must be positive, got {height}x{width}")
    sy, sx = height / DTU_SIZE[0], width / DTU_SIZE[1]
    return torch.tensor(
        [
            [DTU_FOCAL * sx, 0.0, DTU_PRINCIPAL[0] * sx],
            [0.0, DTU_FOCAL * sy, DTU_PRINCIPAL[1] * sy],
            [0.0, 0.0, 1.0],
        ],
        dtype=torch.float64,
    )


def look_at_extrinsic(center: Tensor, target: Tensor, up: Tensor) -> Tensor:
    """[4,4] world-to-camera ``[R | t]`` of a camera at ``center`` [3] looking at ``target`` [3].

    OpenCV frame: x right, y down, z forward; ``up`` [3] is the world direction that appears upwards.
    """
    forward = target - center
    forward = forward / forward.norm()
    right = torch.linalg.cross(forward, -up)
    right = right / right.norm()
    down = torch.linalg.cross(forward, right)
    rotation = torch.stack([right, down, forward])  # rows: camera axes in world coordinates
    extrinsic = torch.eye(4, dtype=torch.float64)
    extrinsic[:3, :3] = rotation
    extrinsic[:3, 3] = -rotation @ center
    return extrinsic


def dtu_extrinsics(num_views: int, baseline: float = 80.0) -> Tensor:
    """[V,4,4] world-to-camera matrices: a reference camera and V-1 sources around it.

    The sources sit on a ring of radius ``baseline`` mm around the reference centre (small DTU-like
    baselines) and all cameras look at a common point ``SCENE_DISTANCE`` mm in front of the reference.
    The world frame is tilted so that no matrix is an identity or axis-aligned.
    """
    if num_views < 2:
        raise ValueError(f"need a reference and at least one source view, got num_views={num_views}")
    tilt = torch.tensor([0.3, -0.2, 0.1], dtype=torch.float64)
    world_from_local = torch.linalg.matrix_exp(
        torch.tensor(
            [[0.0, -tilt[2], tilt[1]], [tilt[2], 0.0, -tilt[0]], [-tilt[1], tilt[0], 0.0]],
            dtype=torch.float64,
        )
    )
    offset = torch.tensor([120.0, -40.0, 300.0], dtype=torch.float64)
    target = world_from_local @ torch.tensor([0.0, 0.0, SCENE_DISTANCE], dtype=torch.float64) + offset
    up = world_from_local @ torch.tensor([0.0, -1.0, 0.0], dtype=torch.float64)
    centers = [torch.zeros(3, dtype=torch.float64)]
    for i in range(num_views - 1):
        angle = 2.0 * math.pi * i / (num_views - 1) + 0.4
        radius = baseline * (1.0 + 0.25 * (i % 2))
        centers.append(
            torch.tensor([radius * math.cos(angle), radius * math.sin(angle), 0.0], dtype=torch.float64)
        )
    return torch.stack([look_at_extrinsic(world_from_local @ c + offset, target, up) for c in centers])


def dtu_like_batch(
    height: int,
    width: int,
    num_views: int,
    batch_size: int = 1,
    seed: int = 0,
    device: str | torch.device = "cpu",
) -> MVSBatch:
    """A random batch with the ``MVSBatch`` contract: random RGB images, DTU-like cameras and depth range.

    Returns images [B,V,3,H,W] float32 in [0,1], intrinsics [B,V,3,3], extrinsics [B,V,4,4] float32,
    depth_min / depth_max [B] float64 (425 / 1065 mm), a ground-truth depth [B,H,W] (a smooth surface
    inside the depth range) with an all-true mask, scan names and view ids.
    """
    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    generator = torch.Generator().manual_seed(seed)
    images = torch.rand(batch_size, num_views, 3, height, width, generator=generator)
    intrinsics = dtu_intrinsics(height, width).expand(batch_size, num_views, 3, 3).float()
    extrinsics = dtu_extrinsics(num_views).expand(batch_size, num_views, 4, 4).float()
    ys = torch.linspace(-1.0, 1.0, height, dtype=torch.float64).view(height, 1)
    xs = torch.linspace(-1.0, 1.0, width, dtype=torch.float64).view(1, width)
    surface = SCENE_DISTANCE + 60.0 * torch.sin(2.0 * xs) * torch.cos(1.5 * ys) + 20.0 * ys
    depth = surface.float().expand(batch_size, height, width)
    batch: MVSBatch = {
        "images": images.to(device),
        "intrinsics": intrinsics.contiguous().to(device),
        "extrinsics": extrinsics.contiguous().to(device),
        "depth_min": torch.full((batch_size,), DTU_DEPTH_MIN, dtype=torch.float64, device=device),
        "depth_max": torch.full((batch_size,), DTU_DEPTH_MAX, dtype=torch.float64, device=device),
        "depth": depth.contiguous().to(device),
        "mask": torch.ones(batch_size, height, width, dtype=torch.bool, device=device),
        "scan": [f"bench{i}" for i in range(batch_size)],
        "view_ids": torch.arange(num_views).expand(batch_size, num_views).contiguous().to(device),
    }
    return batch


def project(points_world: Tensor, intrinsic: Tensor, extrinsic: Tensor) -> tuple[Tensor, Tensor]:
    """Pixel coordinates [N,2] and depths [N] of world points [N,3] in a camera (float64 math)."""
    cam = points_world.double() @ extrinsic[:3, :3].double().T + extrinsic[:3, 3].double()
    pix = cam @ intrinsic.double().T
    return pix[:, :2] / pix[:, 2:3], cam[:, 2]
