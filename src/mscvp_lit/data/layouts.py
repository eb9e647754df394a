"""On-disk layouts: where the pair file, cameras, images and depth maps of a scan live.

A layout only names files; :class:`~mscvp_lit.data.dataset.MVSDataset` reads and validates them. View ids
always come from the scan's pair.txt, never from counting files, so non-contiguous ids work and
BlendedMVS ``*_masked.jpg`` images are never picked up.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path


class Layout(ABC):
    """File names of one dataset layout. ``lights``: the lighting conditions a sample is made for
    (``(None,)`` where the layout has no lights)."""

    def __init__(self, root: str | Path, lights: tuple[int | None, ...] = (None,)) -> None:
        self.root = Path(root)
        self.lights = tuple(lights)

    @abstractmethod
    def scan_dir(self, scan: str) -> Path:
        """The folder that must exist for ``scan``."""

    @abstractmethod
    def pair_file(self, scan: str) -> Path: ...

    @abstractmethod
    def camera_file(self, scan: str, view: int) -> Path: ...

    @abstractmethod
    def image_file(self, scan: str, view: int, light: int | None) -> Path: ...

    @abstractmethod
    def depth_file(self, scan: str, view: int) -> Path | None:
        """The ground-truth depth of ``view``, or None where this layout / scan has none."""

    def describe(self) -> str:
        return f"{type(self).__name__}({self.root})"


class _DTUCamerasLayout(Layout):
    """What both DTU layouts share: one ``Cameras/`` folder for every scan and ``rect_*`` image names."""

    def pair_file(self, scan: str) -> Path:
        return self.root / "Cameras" / "pair.txt"

    def camera_file(self, scan: str, view: int) -> Path:
        return self.root / "Cameras" / f"{view:08d}_cam.txt"

    def image_file(self, scan: str, view: int, light: int | None) -> Path:
        return self.scan_dir(scan) / f"rect_{view + 1:03d}_{light}_r5000.png"


class DTUTrainLayout(_DTUCamerasLayout):
    """CVP-MVSNet ``dtu-train-128``: ``Cameras/{v:08d}_cam.txt`` (K at 160x128), ``Cameras/pair.txt``,
    ``Rectified/{scan}_train/rect_{v+1:03d}_{light}_r5000.png``, ``Depths/{scan}_train/depth_map_{v:04d}.pfm``."""

    def __init__(self, root: str | Path, lights: tuple[int, ...] = (0, 1, 2, 3, 4, 5, 6)) -> None:
        if not lights:
            raise ValueError("DTU training layout: the list of lights is empty")
        super().__init__(root, tuple(int(light) for light in lights))

    def scan_dir(self, scan: str) -> Path:
        return self.root / "Rectified" / f"{scan}_train"

    def depth_file(self, scan: str, view: int) -> Path | None:
        return self.root / "Depths" / f"{scan}_train" / f"depth_map_{view:04d}.pfm"


class DTUTestLayout(_DTUCamerasLayout):
    """CVP-MVSNet ``dtu-test-1200``: ``Cameras/{v:08d}_cam.txt`` (K at 1600x1200), ``Cameras/pair.txt``,
    ``Rectified/{scan}/rect_{v+1:03d}_{light}_r5000.png`` (light 3). Optional ground-truth depth in
    ``Depths/{scan}/depth_map_{v:04d}.pfm`` is used when that folder exists."""

    def __init__(self, root: str | Path, light: int = 3) -> None:
        super().__init__(root, (int(light),))

    def scan_dir(self, scan: str) -> Path:
        return self.root / "Rectified" / scan

    def depth_file(self, scan: str, view: int) -> Path | None:
        folder = self.root / "Depths" / scan
        return folder / f"depth_map_{view:04d}.pfm" if folder.is_dir() else None


class BlendedMVSLayout(Layout):
    """BlendedMVS low-res: ``{scan}/blended_images/{v:08d}.jpg``, ``{scan}/cams/{v:08d}_cam.txt``,
    ``{scan}/cams/pair.txt``, ``{scan}/rendered_depth_maps/{v:08d}.pfm``."""

    def scan_dir(self, scan: str) -> Path:
        return self.root / scan

    def pair_file(self, scan: str) -> Path:
        return self.root / scan / "cams" / "pair.txt"

    def camera_file(self, scan: str, view: int) -> Path:
        return self.root / scan / "cams" / f"{view:08d}_cam.txt"

    def image_file(self, scan: str, view: int, light: int | None) -> Path:
        return self.root / scan / "blended_images" / f"{view:08d}.jpg"

    def depth_file(self, scan: str, view: int) -> Path | None:
        folder = self.root / scan / "rendered_depth_maps"
        return folder / f"{view:08d}.pfm" if folder.is_dir() else None


IMAGE_SUFFIXES = (".jpg", ".png", ".jpeg", ".JPG", ".PNG")


class MVSNetFolderLayout(Layout):
    """A generic MVSNet scene folder: ``images/{v:08d}.jpg|png``, ``cams/{v:08d}_cam.txt``, ``pair.txt``
    and optional ``depths/{v:08d}.pfm``. ``root`` is one scene (it holds ``pair.txt``; scan name = folder
    name) or a folder of scenes (each sub-folder holding ``pair.txt`` is a scan)."""

    def __init__(self, root: str | Path) -> None:
        super().__init__(root)
        self._single = (self.root / "pair.txt").is_file()

    def available_scans(self) -> list[str]:
        """The scans found under ``root`` (sorted)."""
        if self._single:
            return [self.root.name]
        if not self.root.is_dir():
            return []
        return sorted(p.name for p in self.root.iterdir() if (p / "pair.txt").is_file())

    def scan_dir(self, scan: str) -> Path:
        return self.root if self._single and scan == self.root.name else self.root / scan

    def pair_file(self, scan: str) -> Path:
        return self.scan_dir(scan) / "pair.txt"

    def camera_file(self, scan: str, view: int) -> Path:
        return self.scan_dir(scan) / "cams" / f"{view:08d}_cam.txt"

    def image_file(self, scan: str, view: int, light: int | None) -> Path:
        stem = self.scan_dir(scan) / "images" / f"{view:08d}"
        for suffix in IMAGE_SUFFIXES:
            candidate = stem.with_suffix(suffix)
            if candidate.is_file():
                return candidate
        return stem.with_suffix(".jpg")

    def depth_file(self, scan: str, view: int) -> Path | None:
        folder = self.scan_dir(scan) / "depths"
        return folder / f"{view:08d}.pfm" if folder.is_dir() else None
