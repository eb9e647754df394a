"""Read back one scan of a test run's output folder (depth, confidence, cameras, pairs, images) so that
it can be fused again, e.g. with other thresholds.

Layout (as written by ``mscvp_lit.callbacks.TestTimeWriter``)::

    depth/<scan>/{view:08d}.pfm   confidence/<scan>/{view:08d}.pfm
    cams/<scan>/{view:08d}_cam.txt (K at the depth maps' size)   cams/<scan>/pair.txt
    images/<scan>/{view:08d}.jpg  (optional, for colours)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from mscvp_lit.data.io import read_cam_file, read_image, read_pair_file, read_pfm


def run_scans(run_dir: str | Path) -> list[str]:
    """Scans with depth maps in a run folder."""
    depth_root = Path(run_dir) / "depth"
    if not depth_root.is_dir():
        raise FileNotFoundError(f"{depth_root}: no depth maps in this run folder")
    return sorted(p.name for p in depth_root.iterdir() if p.is_dir())


def load_run_scan(run_dir: str | Path, scan: str) -> dict[str, Any]:
    """Arrays of one scan, views sorted by id.

    Returns:
        dict with ``views`` (ids), ``depths``/``confidences`` [V,H,W] float32, ``intrinsics`` [V,3,3],
        ``extrinsics`` [V,4,4], ``images`` [V,H,W,3] uint8 or None, ``pairs`` (per view, source indices).
    """
    run_dir = Path(run_dir)
    depth_dir = run_dir / "depth" / scan
    views = sorted(int(p.stem) for p in depth_dir.glob("*.pfm"))
    if not views:
        raise FileNotFoundError(f"{depth_dir}: no depth maps")
    depths, confidences, intrinsics, extrinsics, images = [], [], [], [], []
    for view in views:
        name = f"{view:08d}"
        depth = read_pfm(depth_dir / f"{name}.pfm")
        conf_path = run_dir / "confidence" / scan / f"{name}.pfm"
        if not conf_path.is_file():
            raise FileNotFoundError(
                f"{conf_path}: confidence map missing for depth map {depth_dir / name}.pfm"
            )
        confidence = read_pfm(conf_path)
        if confidence.shape != depth.shape:
            raise ValueError(
                f"{conf_path}: shape {confidence.shape} differs from its depth map {depth.shape}"
            )
        camera = read_cam_file(run_dir / "cams" / scan / f"{name}_cam.txt")
        depths.append(depth)
        confidences.append(confidence)
        intrinsics.append(camera.intrinsic)
        extrinsics.append(camera.extrinsic)
        image_path = run_dir / "images" / scan / f"{name}.jpg"
        images.append(
            (read_image(image_path) * 255).round().astype(np.uint8) if image_path.is_file() else None
        )
    have_images = all(i is not None and i.shape[:2] == d.shape for i, d in zip(images, depths))
    pair_path = run_dir / "cams" / scan / "pair.txt"
    position = {v: i for i, v in enumerate(views)}
    if pair_path.is_file():
        table = read_pair_file(pair_path)
        missing = [v for v in views if v not in table]
        if missing:
            raise ValueError(f"{pair_path}: no entry for view(s) {missing}")
        pairs = [[position[s] for s, _ in table[v] if s in position] for v in views]
    else:
        raise FileNotFoundError(f"{pair_path}: pair list missing")
    return {
        "views": views,
        "depths": np.stack(depths),
        "confidences": np.stack(confidences),
        "intrinsics": np.stack(intrinsics),
        "extrinsics": np.stack(extrinsics),
        "images": np.stack(images) if have_images else None,  # type: ignore[arg-type]
        "pairs": pairs,
    }
