"""The on-disk file names of a dataset: :class:`Layout`, which each dataset module subclasses, and how a
layout recognises its folders (:mod:`mscvp_lit.data.detect` asks every registered layout)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from pathlib import Path
from typing import ClassVar


class Layout(ABC):
    """File names of one dataset layout. ``lights``: the lighting conditions a sample is made for
    (``(None,)`` where the layout has no lights). A layout only names files;
    :class:`~mscvp_lit.data.dataset.MVSDataset` reads and validates them.

    A layout that sets ``option`` (its ``data=`` choice), ``title`` and ``expected`` (what its root holds,
    for advice) is registered in ``Layout.detected`` and recognises its folders with :meth:`roots_at` and
    :meth:`roots_within`, by file and folder names only; subclasses share their base's entry. ``rank``
    orders the advice when a folder holds several layouts.
    """

    option: ClassVar[str | None] = None
    title: ClassVar[str] = ""
    expected: ClassVar[str] = ""
    rank: ClassVar[int] = 0
    detected: ClassVar[dict[str, type[Layout]]] = {}

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        if cls.option is not None and cls.option not in Layout.detected:
            Layout.detected[cls.option] = cls

    @classmethod
    def roots_at(cls, folder: Path, children: Sequence[Path]) -> list[Path]:
        """The data roots of this layout that ``folder`` (sub-folders ``children``) shows: the folder
        itself, its parent (one scan given for the data set), or none."""
        return []

    @classmethod
    def roots_within(cls, children: Sequence[Path]) -> list[Path]:
        """Roots among the sub-folders, asked only when no layout recognises the folder itself (a folder
        that holds data roots)."""
        return []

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
