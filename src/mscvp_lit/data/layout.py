"""The on-disk file names of a dataset: :class:`Layout`, which each dataset module subclasses."""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path


class Layout(ABC):
    """File names of one dataset layout. ``lights``: the lighting conditions a sample is made for
    (``(None,)`` where the layout has no lights). A layout only names files;
    :class:`~mscvp_lit.data.dataset.MVSDataset` reads and validates them."""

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

    def available_scans(self) -> list[str] | None:
        """The scans found under ``root`` (sorted), named in hints; None where the layout cannot list them."""
        return None

    def scan_option(self, scan: str) -> str:
        """How ``scan`` is written in a ``data.*_scans`` override (its name, unless a layout numbers them)."""
        return scan

    def describe(self) -> str:
        return f"{type(self).__name__}({self.root})"
