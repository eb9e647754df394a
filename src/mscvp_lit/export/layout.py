"""File names of a test run's outputs: written during ``trainer.test``, read back to fuse a finished run.

Under the run's output dir::

    depth/<scan>/{view:08d}.pfm            confidence/<scan>/{view:08d}.pfm
    cams/<scan>/{view:08d}_cam.txt         K (at the depth maps' size) and extrinsic; cams/<scan>/pair.txt
    images/<scan>/{view:08d}.jpg           reference image at the depth maps' size (colours for re-fusion)
    previews/<scan>/{view:08d}_depth.png   _confidence.png   _error.png (where GT depth exists)
    figures/<scan>_{view:08d}_range.png    per-level depth search range (paper Fig. 3b)
    points/<scan>.ply                      fused coloured point cloud
    gipuma/<scan>/                         fusibile workspace (optional)
    pointcloud_metrics.json                per-scan and mean metrics
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class RunLayout:
    """The paths of one run's test outputs under ``root``."""

    root: Path

    def depth(self, scan: str, view: int) -> Path:
        return self.root / "depth" / scan / f"{view:08d}.pfm"

    def confidence(self, scan: str, view: int) -> Path:
        return self.root / "confidence" / scan / f"{view:08d}.pfm"

    def camera(self, scan: str, view: int) -> Path:
        return self.root / "cams" / scan / f"{view:08d}_cam.txt"

    def pair_list(self, scan: str) -> Path:
        return self.root / "cams" / scan / "pair.txt"

    def image(self, scan: str, view: int) -> Path:
        return self.root / "images" / scan / f"{view:08d}.jpg"

    def preview(self, scan: str, view: int, kind: str) -> Path:
        """``kind``: depth, confidence or error."""
        return self.root / "previews" / scan / f"{view:08d}_{kind}.png"

    def range_figure(self, scan: str, view: int) -> Path:
        return self.root / "figures" / f"{scan}_{view:08d}_range.png"

    def points(self, name: str) -> Path:
        """The cloud ``points/<name>.ply`` (``name``: the scan, or the scan with its fusion settings)."""
        return self.root / "points" / f"{name}.ply"

    def gipuma(self, scan: str) -> Path:
        return self.root / "gipuma" / scan

    @property
    def metrics(self) -> Path:
        return self.root / "pointcloud_metrics.json"

    def scans(self) -> list[str]:
        """Scans with depth maps."""
        depth_root = self.root / "depth"
        if not self.root.is_dir():
            raise FileNotFoundError(f"{self.root}: the run folder does not exist")
        if not depth_root.is_dir():
            raise FileNotFoundError(f"{depth_root}: no depth maps in this run folder")
        return sorted(p.name for p in depth_root.iterdir() if p.is_dir())

    def views(self, scan: str) -> list[int]:
        """View ids of the scan's depth maps, sorted."""
        depth_dir = self.root / "depth" / scan
        views = sorted(int(p.stem) for p in depth_dir.glob("*.pfm"))
        if not views:
            raise FileNotFoundError(f"{depth_dir}: no depth maps")
        return views
