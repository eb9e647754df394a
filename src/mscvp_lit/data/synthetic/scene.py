"""Procedural scenes: textured primitives on a textured ground inside a textured backdrop, and exact
ray casting against them.

Two arrangements (``ARRANGEMENTS``): ``tabletop`` (primitives resting on one fixed ground inside one fixed
backdrop: under the fixed camera arc every pixel of a view has nearly the same depth in every scene, so
a network can learn the depth from where a pixel is and what its texture looks like, without matching)
and ``scattered`` (primitives at random positions and orientations throughout the depth range, ground
height, backdrop radius and every surface's texture scale random per scene: no pixel position and no
texture frequency tells the depth, only the parallax between views does).

World frame (mm): the scene centre is the origin, y points down (like the camera frame), the ground is
the plane ``y = ground_y`` (below the centre) and the backdrop is the inside of a sphere of radius
``backdrop_radius`` around the origin. The cameras sit outside the backdrop; only its far side (seen from
the cameras) is rendered, so it closes every ray at a bounded depth.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

BACKDROP, GROUND = 0, 1
"""Surface ids of the backdrop and the ground; primitives are numbered from 2."""
DEFAULT_ARRANGEMENT = "tabletop"
"""The arrangement of the built-in scenes unless one is asked for; unnamed in records and cache folders."""
ARRANGEMENTS = (DEFAULT_ARRANGEMENT, "scattered")
"""How a scene places its surfaces (module docstring)."""


@dataclass(frozen=True)
class Sphere:
    centre: np.ndarray  # [3]
    radius: float


@dataclass(frozen=True)
class Box:
    """An oriented box: ``x_world = rotation @ x_box + centre``, ``|x_box| <= half_size`` per axis."""

    centre: np.ndarray  # [3]
    half_size: np.ndarray  # [3]
    rotation: np.ndarray  # [3, 3]


@dataclass(frozen=True)
class Scene:
    """One synthetic scene. ``primitives[i]`` has surface id ``i + 2``; ``texture_seeds[s]`` seeds
    surface s's texture and ``texture_scales[s]`` (default 1 for every surface) scales its pattern."""

    primitives: list[Sphere | Box]
    ground_y: float = 60.0
    backdrop_radius: float = 300.0
    seed: int = 0
    texture_seeds: list[int] = field(default_factory=list)
    texture_scales: list[float] = field(default_factory=list)

    def texture_scale(self, surface: int) -> float:
        return self.texture_scales[surface] if self.texture_scales else 1.0


def matmul(rows: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """``rows @ matrix`` for many rows and a tiny matrix or vector, without BLAS threads (which are slow
    for such shapes on a busy machine)."""
    if matrix.ndim == 1:
        return np.einsum("ij,j->i", rows, matrix)
    return np.einsum("ij,jk->ik", rows, matrix)


def _rotation(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """Rotation about y (yaw), then x (pitch), then z (roll); radians."""
    cy, sy, cp, sp, cr, sr = (
        np.cos(yaw),
        np.sin(yaw),
        np.cos(pitch),
        np.sin(pitch),
        np.cos(roll),
        np.sin(roll),
    )
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    rz = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    return ry @ rx @ rz


def random_scene(seed: int) -> Scene:
    """A deterministic random scene for ``seed``: 2-3 spheres, 1-2 boxes and 1-2 tilted slabs resting on
    the ground within ~120 mm of the centre."""
    rng = np.random.default_rng(seed)
    ground_y = 60.0
    primitives: list[Sphere | Box] = []
    count = {
        "sphere": int(rng.integers(2, 4)),
        "box": int(rng.integers(1, 3)),
        "slab": int(rng.integers(1, 3)),
    }
    angles = rng.permutation(np.linspace(0, 2 * np.pi, sum(count.values()), endpoint=False))
    angles = angles + rng.uniform(-0.3, 0.3, size=angles.shape)
    slot = 0
    for kind, n in count.items():
        for _ in range(n):
            dist = rng.uniform(20.0, 110.0)
            x, z = dist * np.cos(angles[slot]), dist * np.sin(angles[slot])
            slot += 1
            if kind == "sphere":
                radius = float(rng.uniform(25.0, 50.0))
                primitives.append(Sphere(np.array([x, ground_y - radius, z]), radius))
            elif kind == "box":
                half = rng.uniform([18.0, 15.0, 18.0], [40.0, 45.0, 40.0])
                rot = _rotation(rng.uniform(0, np.pi), 0.0, 0.0)
                primitives.append(Box(np.array([x, ground_y - half[1], z]), half, rot))
            else:
                half = np.array([rng.uniform(35.0, 60.0), rng.uniform(30.0, 50.0), 3.0])
                rot = _rotation(rng.uniform(0, np.pi), rng.uniform(-0.6, -0.2), 0.0)
                primitives.append(Box(np.array([x, ground_y - 0.8 * half[1], z]), half, rot))
    texture_seeds = [int(s) for s in rng.integers(0, 2**31 - 1, size=2 + len(primitives))]
    return Scene(primitives, ground_y=ground_y, seed=seed, texture_seeds=texture_seeds)


SCATTER_RADIUS_MM = 220.0
"""Every surface of a ``scattered`` scene's primitives lies within this distance of the centre."""


def _uniform_in_ball(rng: np.random.Generator, radius: float) -> np.ndarray:
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    return radius * rng.uniform() ** (1.0 / 3.0) * direction


def scattered_scene(seed: int) -> Scene:
    """A deterministic random ``scattered`` scene for ``seed``: 10-16 spheres, boxes and slabs in any
    orientation, each wholly inside a ball of radius 220 mm around the centre (so inside the DTU depth
    range, 425-1065 mm, of the camera arc), the ground 40-140 mm below the centre, the backdrop radius
    240-380 mm, and each surface's texture scaled by a log-uniform factor in [0.5, 2]."""
    rng = np.random.default_rng(seed)
    ground_y = float(rng.uniform(40.0, 140.0))
    backdrop_radius = float(rng.uniform(240.0, 380.0))
    primitives: list[Sphere | Box] = []
    for _ in range(int(rng.integers(10, 17))):
        kind = rng.choice(["sphere", "box", "slab"], p=[0.4, 0.35, 0.25])
        rot = _rotation(*rng.uniform(-np.pi, np.pi, size=3))
        if kind == "sphere":
            radius = float(rng.uniform(20.0, 60.0))
            primitives.append(Sphere(_uniform_in_ball(rng, SCATTER_RADIUS_MM - radius), radius))
            continue
        if kind == "box":
            half = rng.uniform([15.0, 15.0, 15.0], [45.0, 45.0, 45.0])
        else:
            half = np.array([rng.uniform(35.0, 75.0), rng.uniform(25.0, 55.0), 3.0])
        centre = _uniform_in_ball(rng, SCATTER_RADIUS_MM - float(np.linalg.norm(half)))
        primitives.append(Box(centre, half, rot))
    surfaces = 2 + len(primitives)
    texture_seeds = [int(s) for s in rng.integers(0, 2**31 - 1, size=surfaces)]
    texture_scales = [float(s) for s in np.exp(rng.uniform(np.log(0.5), np.log(2.0), size=surfaces))]
    return Scene(
        primitives,
        ground_y=ground_y,
        backdrop_radius=backdrop_radius,
        seed=seed,
        texture_seeds=texture_seeds,
        texture_scales=texture_scales,
    )


def make_scene(arrangement: str, seed: int) -> Scene:
    """The scene of ``arrangement`` (``ARRANGEMENTS``) for ``seed``."""
    if arrangement == "tabletop":
        return random_scene(seed)
    if arrangement == "scattered":
        return scattered_scene(seed)
    raise ValueError(f"unknown scene arrangement {arrangement!r}; choose from {', '.join(ARRANGEMENTS)}")


@dataclass(frozen=True)
class RayHits:
    """Nearest hits of N rays ``origin + z * directions`` (z = depth along the camera axis when the
    directions have unit camera-z).

    depth:   [N] float64, the ray parameter z of the hit (inf where nothing is hit).
    surface: [N] int64, surface id (BACKDROP, GROUND, primitive index + 2), -1 where nothing is hit.
    points:  [N, 3] world hit points.
    normals: [N, 3] unit normals facing the ray origin.
    """

    depth: np.ndarray
    surface: np.ndarray
    points: np.ndarray
    normals: np.ndarray


def _sphere_hit(
    origin: np.ndarray, dirs: np.ndarray, centre: np.ndarray, radius: float, far: bool
) -> np.ndarray:
    oc = origin - centre
    a = np.einsum("ij,ij->i", dirs, dirs)
    b = 2.0 * matmul(dirs, oc)
    c = float(oc @ oc) - radius * radius
    disc = b * b - 4.0 * a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    z = (-b + root) / (2.0 * a) if far else (-b - root) / (2.0 * a)
    return np.where((disc >= 0) & (z > 1e-6), z, np.inf)


def _box_hit(origin: np.ndarray, dirs: np.ndarray, box: Box) -> tuple[np.ndarray, np.ndarray]:
    """Slab test in the box frame; returns (z [N], box-frame normal [N, 3] of the entry face)."""
    o = box.rotation.T @ (origin - box.centre)
    d = matmul(dirs, box.rotation)  # rows: R^T d
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t1 = (-box.half_size - o) * inv
        t2 = (box.half_size - o) * inv
    t_near = np.minimum(t1, t2)
    t_far = np.maximum(t1, t2)
    t_near = np.where(np.isnan(t_near), -np.inf, t_near)
    t_far = np.where(np.isnan(t_far), np.inf, t_far)
    entry = t_near.max(axis=1)
    exit_ = t_far.min(axis=1)
    hit = (exit_ >= entry) & (entry > 1e-6)
    axis = t_near.argmax(axis=1)
    normal = np.zeros_like(d)
    rows = np.arange(d.shape[0])
    normal[rows, axis] = -np.sign(d[rows, axis])
    return np.where(hit, entry, np.inf), matmul(normal, box.rotation.T)


def cast_rays(scene: Scene, origin: np.ndarray, dirs: np.ndarray) -> RayHits:
    """Nearest hit of every ray ``origin + z * dirs`` ([3], [N, 3]) with the scene."""
    n = dirs.shape[0]
    best = _sphere_hit(origin, dirs, np.zeros(3), scene.backdrop_radius, far=True)
    surface = np.where(np.isfinite(best), BACKDROP, -1).astype(np.int64)
    normals = np.zeros((n, 3))
    with np.errstate(divide="ignore", invalid="ignore"):
        z_ground = (scene.ground_y - origin[1]) / dirs[:, 1]
    ground_pts = origin + z_ground[:, None] * dirs
    inside = np.einsum("ij,ij->i", ground_pts, ground_pts) < scene.backdrop_radius**2
    z_ground = np.where((z_ground > 1e-6) & inside, z_ground, np.inf)
    take = z_ground < best
    best = np.where(take, z_ground, best)
    surface[take] = GROUND
    box_normals: dict[int, np.ndarray] = {}
    for idx, prim in enumerate(scene.primitives):
        if isinstance(prim, Sphere):
            z = _sphere_hit(origin, dirs, prim.centre, prim.radius, far=False)
        else:
            z, box_normals[idx] = _box_hit(origin, dirs, prim)
        take = z < best
        best = np.where(take, z, best)
        surface[take] = idx + 2
    points = origin + np.where(np.isfinite(best), best, 0.0)[:, None] * dirs
    normals[surface == BACKDROP] = -points[surface == BACKDROP] / scene.backdrop_radius
    normals[surface == GROUND] = np.array([0.0, -1.0, 0.0])
    for idx, prim in enumerate(scene.primitives):
        sel = surface == idx + 2
        if not sel.any():
            continue
        if isinstance(prim, Sphere):
            normals[sel] = (points[sel] - prim.centre) / prim.radius
        else:
            normals[sel] = box_normals[idx][sel]
    return RayHits(depth=best, surface=surface, points=points, normals=normals)


def sample_surfaces(scene: Scene, spacing: float, ground_half_extent: float, seed: int) -> np.ndarray:
    """Points on the primitives and on the ground square ``|x|, |z| <= ground_half_extent``, about one
    per ``spacing**2`` mm^2 (uniform random, deterministic for ``seed``). Returns [M, 3] float64; hidden
    parts (inside other primitives, under the ground) are included and must be filtered by visibility."""
    rng = np.random.default_rng(seed)
    density = 1.0 / spacing**2
    chunks = []
    side = 2.0 * ground_half_extent
    n = int(side * side * density)
    xz = rng.uniform(-ground_half_extent, ground_half_extent, size=(n, 2))
    chunks.append(np.column_stack([xz[:, 0], np.full(n, scene.ground_y), xz[:, 1]]))
    for prim in scene.primitives:
        if isinstance(prim, Sphere):
            n = int(4 * np.pi * prim.radius**2 * density)
            v = rng.normal(size=(n, 3))
            v /= np.linalg.norm(v, axis=1, keepdims=True)
            chunks.append(prim.centre + prim.radius * v)
        else:
            h = prim.half_size
            for axis in range(3):
                u, w = [a for a in range(3) if a != axis]
                area = 4.0 * h[u] * h[w]
                for sign in (-1.0, 1.0):
                    m = int(area * density)
                    local = rng.uniform(-1.0, 1.0, size=(m, 3)) * h
                    local[:, axis] = sign * h[axis]
                    chunks.append(matmul(local, prim.rotation.T) + prim.centre)
    return np.concatenate(chunks, axis=0)
