"""DTU: the CVP-MVSNet ``dtu-train-128`` (training / validation) and ``dtu-test-1200`` (evaluation)
layouts, the standard MVSNet scan split and :class:`DTUDataModule` (``conf/data/dtu.yaml``)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..base import Layout, MVSDataModule
from ..samples import DepthPolicy

# The standard DTU scan split used by MVSNet, CVP-MVSNet and MSCVP-MVSNet (scan numbers).
DTU_TRAIN_SCANS: tuple[int, ...] = (
    2, 6, 7, 8, 14, 16, 18, 19, 20, 22, 30, 31, 36, 39, 41, 42, 44, 45, 46, 47,
    50, 51, 52, 53, 55, 57, 58, 60, 61, 63, 64, 65, 68, 69, 70, 71, 72, 74, 76, 83,
    84, 85, 87, 88, 89, 90, 91, 92, 93, 94, 95, 96, 97, 98, 99, 100, 101, 102, 103, 104,
    105, 107, 108, 109, 111, 112, 113, 115, 116, 119, 120, 121, 122, 123, 124, 125, 126, 127, 128,
)  # fmt: skip
"""The 79 training scans."""

DTU_VAL_SCANS: tuple[int, ...] = (3, 5, 17, 21, 28, 35, 37, 38, 40, 43, 56, 59, 66, 67, 82, 86, 106, 117)
"""The 18 validation scans."""

DTU_TEST_SCANS: tuple[int, ...] = (
    1,
    4,
    9,
    10,
    11,
    12,
    13,
    15,
    23,
    24,
    29,
    32,
    33,
    34,
    48,
    49,
    62,
    75,
    77,
    110,
    114,
    118,
)
"""The 22 evaluation scans."""


def dtu_scan_name(scan: int | str) -> str:
    """DTU scan number -> name: ``24 -> "scan24"``; a name is returned unchanged."""
    if isinstance(scan, int):
        return f"scan{scan}"
    text = str(scan)
    return f"scan{int(text)}" if text.isdigit() else text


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


def _names(scans: Sequence[int | str] | None, what: str) -> list[str]:
    if scans is None:
        raise ValueError(f"{what} is not set")
    return [dtu_scan_name(s) for s in scans]


class DTUDataModule(MVSDataModule):
    """DTU: training / validation from the CVP-MVSNet ``dtu-train-128`` layout at ``train_root``
    (default ``root``), test from the ``dtu-test-1200`` layout at ``test_root`` (default ``root``).

    Args (beyond :class:`MVSDataModule`):
        train_scans, val_scans, test_scans: DTU scan numbers (or names); None: the standard split
            (:data:`DTU_TRAIN_SCANS` / :data:`DTU_VAL_SCANS` / :data:`DTU_TEST_SCANS`: 79 / 18 / 22 scans).
        train_lights: lights of the training samples (0-6); val_lights (default: train_lights).
        test_light: the light of the test images (3).
    """

    option = "dtu"
    # the training and evaluation sets may come from separate roots (else both from root)
    root_keys = ("train_root", "test_root")

    def __init__(
        self,
        root: str | Path | None = None,
        train_root: str | Path | None = None,
        test_root: str | Path | None = None,
        train_scans: Sequence[int | str] | None = None,
        val_scans: Sequence[int | str] | None = None,
        test_scans: Sequence[int | str] | None = None,
        train_lights: Sequence[int] = (0, 1, 2, 3, 4, 5, 6),
        val_lights: Sequence[int] | None = None,
        test_light: int = 3,
        **kwargs: Any,
    ) -> None:
        super().__init__(root=root, **kwargs)
        self.train_root = Path(train_root) if train_root is not None else None
        self.test_root = Path(test_root) if test_root is not None else None
        self.scans = {
            "train": _names(DTU_TRAIN_SCANS if train_scans is None else train_scans, "train_scans"),
            "val": _names(DTU_VAL_SCANS if val_scans is None else val_scans, "val_scans"),
            "test": _names(DTU_TEST_SCANS if test_scans is None else test_scans, "test_scans"),
        }
        self.lights = {
            "train": tuple(train_lights),
            "val": tuple(val_lights if val_lights is not None else train_lights),
        }
        self.test_light = int(test_light)

    def _root_of(self, split: str) -> Path:
        """``test_root`` for the test split, ``train_root`` for the others; ``root`` where that is None."""
        key = "test_root" if split == "test" else "train_root"
        return self._require_root(key if getattr(self, key) is not None else "root")

    def _source(self, split: str) -> tuple[Layout, list[str], DepthPolicy]:
        if split == "test":
            return (
                DTUTestLayout(self._root_of("test"), self.test_light),
                self.scans["test"],
                "optional",
            )
        layout = DTUTrainLayout(self._root_of("train"), tuple(int(x) for x in self.lights[split]))
        return layout, self.scans[split], "required"
