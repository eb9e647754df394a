"""The files of one tested view (depth / confidence maps, camera, image, previews, range figure) and the
pair list of a scan, at the names of ``layout.py``."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from mscvp_lit.export.layout import RunLayout
from mscvp_lit.export.records import ViewRecord
from mscvp_lit.export.visualization import (
    colorize_confidence,
    colorize_depth,
    depth_range_figure,
    error_panel,
    preview_panel,
    write_png,
)
from mscvp_lit.formats import CameraFile, write_cam_file, write_image, write_pair_file, write_pfm

CAM_DEPTH_PLANES = 256  # depth line of the written camera files: min, (max - min) / 256, 256, max


@dataclass(frozen=True)
class ViewFiles:
    """Which per-view files to write.

    maps: PFM depth / confidence. cameras: camera files and each scan's pair list (scores 0), and
    images: reference images, which ``python -m mscvp_lit.export --run-dir`` needs to fuse again.
    previews: colourised PNGs. range_row_fraction: the image row of the range figure (fraction of the
    height). error_vmax: colour-scale maximum of the error preview (scene units, mm on DTU; None: the
    95th percentile of the view's errors, :func:`~mscvp_lit.export.visualization.error_scale`).
    """

    maps: bool = True
    cameras: bool = True
    images: bool = True
    previews: bool = True
    range_row_fraction: float = 0.5
    error_vmax: float | None = None

    def write(self, layout: RunLayout, record: ViewRecord) -> np.ndarray | None:
        """Write the view's files; returns its range figure [h,w,3] uint8 (None without ``record.levels``)."""
        scan, view = record.scan, record.view
        if self.maps:
            write_pfm(layout.depth(scan, view), record.depth)
            write_pfm(layout.confidence(scan, view), record.confidence)
        if self.cameras:
            camera = CameraFile(
                extrinsic=record.extrinsic,
                intrinsic=record.intrinsic,
                depth_min=record.depth_min,
                depth_interval=(record.depth_max - record.depth_min) / CAM_DEPTH_PLANES,
                depth_num=CAM_DEPTH_PLANES,
                depth_max=record.depth_max,
            )
            write_cam_file(layout.camera(scan, view), camera)
        if self.images:
            write_image(layout.image(scan, view), record.image)
        if self.previews:  # at least 320 px wide, over a colour bar with its scale
            low, high = record.depth_min, record.depth_max
            depth = colorize_depth(record.depth, low, high)
            write_png(
                layout.preview(scan, view, "depth"),
                preview_panel(depth, low, high, cv2.COLORMAP_TURBO, "depth"),
            )
            confidence = colorize_confidence(record.confidence)
            write_png(
                layout.preview(scan, view, "confidence"),
                preview_panel(confidence, 0.0, 1.0, cv2.COLORMAP_INFERNO, "confidence"),
            )
            if record.depth_gt is not None and (record.depth_gt > 0).any():
                panel = error_panel(record.depth, record.depth_gt, record.depth_gt > 0, self.error_vmax)
                write_png(layout.preview(scan, view, "error"), panel)
        if not record.levels:
            return None
        figure = depth_range_figure(
            record.levels, record.depth_gt, row_fraction=self.range_row_fraction, title=f"{scan} view {view}"
        )
        write_png(layout.range_figure(scan, view), figure)
        return figure

    def write_pair_list(self, layout: RunLayout, scan: str, pairs: Mapping[int, Sequence[int]]) -> None:
        """The scan's pair list (view id -> source ids), with the cameras."""
        if self.cameras:
            write_pair_file(
                layout.pair_list(scan), {v: [(s, 0.0) for s in sources] for v, sources in pairs.items()}
            )
