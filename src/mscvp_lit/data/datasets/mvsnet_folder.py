"""A generic MVSNet scene folder (``images/``, ``cams/``, ``pair.txt``, optional ``depths/``), as
``python -m mscvp_lit.colmap`` writes one: :class:`MVSNetFolderLayout` and :class:`MVSNetFolderDataModule`
(``conf/data/mvsnet_folder.yaml``)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..base import Layout, MVSDataModule
from ..samples import DepthPolicy

IMAGE_SUFFIXES = (".jpg", ".png", ".jpeg", ".JPG", ".PNG")


class MVSNetFolderLayout(Layout):
    """A generic MVSNet scene folder: ``images/{v:08d}.jpg|png``, ``cams/{v:08d}_cam.txt``, ``pair.txt``
    and optional ``depths/{v:08d}.pfm``. ``root`` is one scene (it holds ``pair.txt``; scan name = folder
    name) or a folder of scenes (each sub-folder holding ``pair.txt`` is a scan)."""

    option, title, rank = "mvsnet_folder", "MVSNet scene folder", 1
    expected = "pair.txt, cams/ and images/ (or sub-folders holding them)"

    @staticmethod
    def _is_scene(folder: Path) -> bool:
        return (folder / "pair.txt").is_file() and (
            (folder / "images").is_dir() or (folder / "cams").is_dir()
        )

    @classmethod
    def roots_at(cls, folder: Path, children: Sequence[Path]) -> list[Path]:
        return [folder] if cls._is_scene(folder) or any(cls._is_scene(c) for c in children) else []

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


class MVSNetFolderDataModule(MVSDataModule):
    """Generic MVSNet scene folder(s) (``images/``, ``cams/``, ``pair.txt``, optional ``depths/``).
    Each split reads ``{split}_scans`` or, when None, every scan found under ``root``."""

    option = "mvsnet_folder"

    def __init__(
        self,
        root: str | Path | None = None,
        train_scans: Sequence[str] | None = None,
        val_scans: Sequence[str] | None = None,
        test_scans: Sequence[str] | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(root=root, **kwargs)
        self.explicit = {"train": train_scans, "val": val_scans, "test": test_scans}

    def _source(self, split: str) -> tuple[Layout, list[str], DepthPolicy]:
        layout = MVSNetFolderLayout(self._require_root())
        explicit = self.explicit[split]
        scans = [str(s) for s in explicit] if explicit is not None else layout.available_scans()
        return layout, scans, "optional" if split == "test" else "required"
