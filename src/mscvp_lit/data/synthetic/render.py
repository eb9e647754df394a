"""A DTU-like camera arc, exact depth maps by ray casting, and Lambertian shading under several lights.

Pixel convention: pixel (row i, column j) is the ray through image point (u, v) = (j, i), i.e. pixel
centres at integer coordinates (the MVSNet warping convention).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scene import Scene, cast_rays, matmul
from .texture import surface_albedo

CAMERA_DISTANCE_MM = 650.0
"""Distance of every camera centre from the scene centre (DTU: objects ~650 mm away)."""
DTU_DEPTH_MIN, DTU_DEPTH_INTERVAL = 425.0, 2.5
"""The depth line of DTU camera files: depth range 425 .. 425 + 256 * 2.5 = 1065 mm."""
FOCAL_PER_WIDTH = 1.8
"""fx = fy = 1.8 * image width: a ~31 degree horizontal field of view, like DTU."""


@dataclass(frozen=True)
class Camera:
    """extrinsic [4, 4] world-to-camera, intrinsic [3, 3] at (height, width)."""

    extrinsic: np.ndarray
    intrinsic: np.ndarray
    height: int
    width: int

    @property
    def centre(self) -> np.ndarray:
        rot, t = self.extrinsic[:3, :3], self.extrinsic[:3, 3]
        return -rot.T @ t


def look_at(centre: np.ndarray, target: np.ndarray) -> np.ndarray:
    """World-to-camera [4, 4] of a camera at ``centre`` looking at ``target`` (world y down)."""
    forward = target - centre
    forward /= np.linalg.norm(forward)
    right = np.cross(np.array([0.0, 1.0, 0.0]), forward)
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    rot = np.stack([right, down, forward])
    ext = np.eye(4)
    ext[:3, :3] = rot
    ext[:3, 3] = -rot @ centre
    return ext


def camera_arc(num_views: int, height: int, width: int) -> list[Camera]:
    """``num_views`` cameras on two rows of a sphere of radius 650 mm around the scene centre
    (elevations 25 and 38 degrees, azimuths spread over +-28 degrees), all looking at the centre."""
    focal = FOCAL_PER_WIDTH * width
    intrinsic = np.array([[focal, 0.0, (width - 1) / 2.0], [0.0, focal, (height - 1) / 2.0], [0.0, 0.0, 1.0]])
    rows = (np.radians(25.0), np.radians(38.0))
    per_row = [num_views - num_views // 2, num_views // 2]
    cameras = []
    for elevation, count in zip(rows, per_row, strict=True):
        azimuths = np.radians(np.linspace(-28.0, 28.0, count)) if count > 1 else np.zeros(1)
        for azimuth in azimuths:
            direction = np.array(
                [
                    np.sin(azimuth) * np.cos(elevation),
                    -np.sin(elevation),
                    -np.cos(azimuth) * np.cos(elevation),
                ]
            )
            ext = look_at(CAMERA_DISTANCE_MM * direction, np.zeros(3))
            cameras.append(Camera(ext, intrinsic.copy(), height, width))
    return cameras


def pair_scores(cameras: list[Camera], max_sources: int = 10) -> dict[int, list[tuple[int, float]]]:
    """View id -> best sources first: score peaks at a 10 degree angle between the viewing rays to the
    scene centre (falling faster below than above), like MVSNet's view selection."""
    dirs = np.stack([c.centre / np.linalg.norm(c.centre) for c in cameras])
    pairs = {}
    for i in range(len(cameras)):
        scored = []
        for j in range(len(cameras)):
            if i == j:
                continue
            theta = np.degrees(np.arccos(np.clip(dirs[i] @ dirs[j], -1.0, 1.0)))
            sigma = 4.0 if theta < 10.0 else 15.0
            scored.append((j, float(100.0 * np.exp(-((theta - 10.0) ** 2) / (2 * sigma**2)))))
        scored.sort(key=lambda item: -item[1])
        pairs[i] = scored[:max_sources]
    return pairs


def light_directions(num_lights: int) -> np.ndarray:
    """[L, 3] unit directions towards the lights, spread over the cameras' side of the scene."""
    azimuths = np.radians(np.linspace(-60.0, 60.0, num_lights)) if num_lights > 1 else np.zeros(1)
    elevations = np.radians(np.where(np.arange(num_lights) % 2 == 0, 35.0, 60.0))
    dirs = np.stack(
        [np.sin(azimuths) * np.cos(elevations), -np.sin(elevations), -np.cos(azimuths) * np.cos(elevations)],
        axis=1,
    )
    return dirs / np.linalg.norm(dirs, axis=1, keepdims=True)


@dataclass(frozen=True)
class RenderedView:
    """depth [H, W] float32 (z-depth, mm), surface [H, W] int64 ids, images [L, H, W, 3] float32 in [0, 1]."""

    depth: np.ndarray
    surface: np.ndarray
    images: np.ndarray


def pixel_rays(camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """Camera centre [3] and world ray directions [H*W, 3] with unit camera-z (so the ray parameter is
    the depth)."""
    v, u = np.mgrid[0 : camera.height, 0 : camera.width].astype(np.float64)
    pix = np.stack([u.ravel(), v.ravel(), np.ones(u.size)], axis=1)
    cam_dirs = matmul(pix, np.linalg.inv(camera.intrinsic).T)
    rot = camera.extrinsic[:3, :3]
    return camera.centre, matmul(cam_dirs, rot)  # rows: R^T d


def render_view(scene: Scene, camera: Camera, lights: np.ndarray) -> RenderedView:
    """Ray-cast ``camera`` and shade it under each light (ambient + Lambertian; no shadows)."""
    origin, dirs = pixel_rays(camera)
    hits = cast_rays(scene, origin, dirs)
    albedo = np.zeros((dirs.shape[0], 3))
    for sid in np.unique(hits.surface):
        if sid < 0:
            continue
        sel = hits.surface == sid
        albedo[sel] = surface_albedo(hits.points[sel], scene.texture_seeds[sid], scene.texture_scale(sid))
    lambert = np.clip(matmul(hits.normals, lights.T), 0.0, None)  # [N, L]
    intensity = 0.85 + 0.3 * np.linspace(0.0, 1.0, lights.shape[0])[None, :]
    shade = (0.4 + 0.8 * lambert) * intensity
    images = np.clip(albedo[None, :, :] * shade.T[:, :, None], 0.0, 1.0)
    shape = (camera.height, camera.width)
    depth = np.where(np.isfinite(hits.depth), hits.depth, 0.0).reshape(shape).astype(np.float32)
    return RenderedView(
        depth=depth,
        surface=hits.surface.reshape(shape),
        images=images.reshape(lights.shape[0], *shape, 3).astype(np.float32),
    )
