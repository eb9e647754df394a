"""Read back the scans of a finished test run (depth, confidence, cameras, pair list, images; the file
names of ``layout.py``) as :class:`~mscvp_lit.export.scan.ScanViews`, to fuse and evaluate them again."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mscvp_lit.export.layout import RunLayout
from mscvp_lit.export.scan import ScanViews, source_indices
from mscvp_lit.formats import read_cam_file, read_image, read_pair_file, read_pfm


def run_scans(run_dir: str | Path) -> list[str]:
    """Scans with depth maps in a run folder."""
    return RunLayout(Path(run_dir)).scans()


def load_run_scan(run_dir: str | Path, scan: str) -> ScanViews:
    """One scan of a run folder, views sorted by id (images None unless every view has one at the depth
    maps' size; no ground-truth depth). Raises FileNotFoundError / ValueError naming the file at fault."""
    layout = RunLayout(Path(run_dir))
    views = layout.views(scan)
    depths, confidences, intrinsics, extrinsics, images = [], [], [], [], []
    for view in views:
        depth = read_pfm(layout.depth(scan, view))
        conf_path = layout.confidence(scan, view)
        if not conf_path.is_file():
            raise FileNotFoundError(
                f"{conf_path}: confidence map missing for depth map {layout.depth(scan, view)}"
            )
        confidence = read_pfm(conf_path)
        if confidence.shape != depth.shape:
            raise ValueError(
                f"{conf_path}: shape {confidence.shape} differs from its depth map {depth.shape}"
            )
        camera = read_cam_file(layout.camera(scan, view))
        depths.append(depth)
        confidences.append(confidence)
        intrinsics.append(camera.intrinsic)
        extrinsics.append(camera.extrinsic)
        image_path = layout.image(scan, view)
        images.append(
            (read_image(image_path) * 255).round().astype(np.uint8) if image_path.is_file() else None
        )
    have_images = all(i is not None and i.shape[:2] == d.shape for i, d in zip(images, depths))
    pair_path = layout.pair_list(scan)
    if not pair_path.is_file():
        raise FileNotFoundError(f"{pair_path}: pair list missing")
    pairs = {view: [s for s, _ in sources] for view, sources in read_pair_file(pair_path).items()}
    try:
        sources = source_indices(scan, views, pairs)
    except ValueError as err:
        raise ValueError(f"{pair_path}: {err}") from None
    return ScanViews(
        scan=scan,
        views=views,
        depths=np.stack(depths),
        confidences=np.stack(confidences),
        intrinsics=np.stack(intrinsics),
        extrinsics=np.stack(extrinsics),
        images=np.stack(images) if have_images else None,  # type: ignore[arg-type]
        sources=sources,
    )
