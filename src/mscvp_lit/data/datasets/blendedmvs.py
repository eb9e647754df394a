"""BlendedMVS (low-res, 768x576): :class:`BlendedMVSLayout` and :class:`BlendedMVSDataModule`, whose scans
come from the data set's split lists (``conf/data/blendedmvs.yaml``)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mscvp_lit.errors import DataFormatError
from mscvp_lit.formats import read_scan_list

from ..base import Layout, MVSDataModule
from ..samples import DepthPolicy


class BlendedMVSLayout(Layout):
    """BlendedMVS low-res: ``{scan}/blended_images/{v:08d}.jpg``, ``{scan}/cams/{v:08d}_cam.txt``,
    ``{scan}/cams/pair.txt``, ``{scan}/rendered_depth_maps/{v:08d}.pfm``."""

    option, title, expected, rank = (
        "blendedmvs",
        "BlendedMVS",
        "<scan>/cams/pair.txt and <scan>/blended_images/",
        2,
    )

    @staticmethod
    def _is_scan(folder: Path) -> bool:
        return (folder / "cams").is_dir() and (folder / "blended_images").is_dir()

    @classmethod
    def roots_at(cls, folder: Path, children: Sequence[Path]) -> list[Path]:
        roots = [folder.parent] if cls._is_scan(folder) else []  # one scan given for the data set
        if any(cls._is_scan(child) for child in children):
            roots.append(folder)
        return roots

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

    def available_scans(self) -> list[str]:
        """The scan folders (those holding ``cams/``) under ``root``, sorted."""
        try:
            return sorted(p.name for p in self.root.iterdir() if (p / "cams").is_dir())
        except OSError:
            return []


class BlendedMVSDataModule(MVSDataModule):
    """BlendedMVS low-res layout. Scans come from list files under ``root`` (``train_list``,
    ``val_list``, ``test_list``) unless given explicitly (``train_scans`` ...). Test depth is optional."""

    option = "blendedmvs"

    def __init__(
        self,
        root: str | Path | None = None,
        train_list: str = "training_list.txt",
        val_list: str = "validation_list.txt",
        test_list: str = "validation_list.txt",
        train_scans: Sequence[str] | None = None,
        val_scans: Sequence[str] | None = None,
        test_scans: Sequence[str] | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(root=root, **kwargs)
        self.lists = {"train": train_list, "val": val_list, "test": test_list}
        self.explicit = {"train": train_scans, "val": val_scans, "test": test_scans}

    def _source(self, split: str) -> tuple[Layout, list[str], DepthPolicy]:
        root = self._require_root()
        explicit = self.explicit[split]
        depth: DepthPolicy = "optional" if split == "test" else "required"
        if explicit is not None:
            return BlendedMVSLayout(root), [str(s) for s in explicit], depth
        try:
            scans = read_scan_list(root / self.lists[split])
        except DataFormatError as err:
            err.hint = (
                f"write the list (one scan folder per line), point data.{split}_list at another one, or "
                f"name the scans: data.{split}_scans=[...]"
            )
            raise
        return BlendedMVSLayout(root), scans, depth
