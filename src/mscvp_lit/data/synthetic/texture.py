"""Solid (3-D) textures: a colour for every surface point, so all views of a point agree.

Multi-scale value noise plus a per-surface pattern (checker or stripes) gives texture at every scale
from ~6 mm (about 2-3 px at 650 mm and 160x128) to ~60 mm, enough for stereo matching at every level of
the pyramid.
"""

from __future__ import annotations

import numpy as np

_TABLE_SIZE = 1 << 16


def _lattice_values(ix: np.ndarray, iy: np.ndarray, iz: np.ndarray, table: np.ndarray) -> np.ndarray:
    h = (ix * 73856093) ^ (iy * 19349663) ^ (iz * 83492791)
    return table[h & (_TABLE_SIZE - 1)]


def value_noise(points: np.ndarray, cell: float, table: np.ndarray) -> np.ndarray:
    """Smooth value noise in [0, 1] at ``points`` [N, 3] with lattice spacing ``cell`` (mm). [N]."""
    p = points / cell
    base = np.floor(p)
    f = p - base
    w = f * f * (3.0 - 2.0 * f)  # smoothstep
    i = base.astype(np.int64)
    out = np.zeros(points.shape[0])
    for dx in (0, 1):
        wx = w[:, 0] if dx else 1.0 - w[:, 0]
        for dy in (0, 1):
            wy = w[:, 1] if dy else 1.0 - w[:, 1]
            for dz in (0, 1):
                wz = w[:, 2] if dz else 1.0 - w[:, 2]
                out += wx * wy * wz * _lattice_values(i[:, 0] + dx, i[:, 1] + dy, i[:, 2] + dz, table)
    return out


def surface_albedo(points: np.ndarray, seed: int, scale: float = 1.0) -> np.ndarray:
    """RGB albedo in [0.05, 0.95] at ``points`` [N, 3] for the surface textured with ``seed``, every
    pattern length (noise cells, checker size, stripe period) multiplied by ``scale``. [N, 3]."""
    rng = np.random.default_rng(seed)
    table = rng.random(_TABLE_SIZE)
    cells = (60.0, 28.0, 13.0, 6.0)
    weights = np.array([0.35, 0.3, 0.2, 0.15])
    offset = rng.uniform(-1000.0, 1000.0, size=3)
    shifted = points / scale + offset
    noise = np.zeros(len(points))
    for wt, c in zip(weights, cells, strict=True):
        noise += wt * value_noise(shifted, c, table)
    colour_a, colour_b = rng.uniform(0.1, 1.0, size=(2, 3))
    if rng.random() < 0.5:  # 3-D checker
        size = rng.uniform(12.0, 26.0)
        parity = np.floor(shifted / size).astype(np.int64).sum(axis=1) & 1
        pattern = parity.astype(np.float64)
    else:  # stripes along a random direction
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        period = rng.uniform(14.0, 30.0)
        pattern = 0.5 + 0.5 * np.sin(2.0 * np.pi * np.einsum("ij,j->i", shifted, direction) / period)
    mix = np.clip(0.55 * pattern + 0.45 * noise, 0.0, 1.0)[:, None]
    colour = colour_a * (1.0 - mix) + colour_b * mix
    brightness = 0.95 + 1.2 * (noise - 0.5)
    return np.clip(colour * brightness[:, None], 0.05, 0.95)
