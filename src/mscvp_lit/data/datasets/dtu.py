"""DTU: the CVP-MVSNet ``dtu-train-128`` (training / validation) and ``dtu-test-1200`` (evaluation)
layouts, the standard MVSNet scan split and :class:`DTUDataModule` (``conf/data/dtu.yaml``).

A split's scans are, in this order: the ``data.<split>_scans`` given; the scan list the data folder
carries (``scan_list_train.txt`` / ``scan_list_val.txt`` / ``scan_list_test.txt``, as the CVP-MVSNet
folders do); the standard MVSNet split. An evaluation folder (``Rectified/<scan>/`` only, no
``Rectified/<scan>_train/``) is refused for training and validation with the ``train=false`` command.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mscvp_lit.errors import ConfigError, DataFormatError
from mscvp_lit.formats import read_scan_list

from ..base import SPLITS, Layout, MVSDataModule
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


SCAN_LIST_FILES: dict[str, str] = {
    "train": "scan_list_train.txt",
    "val": "scan_list_val.txt",
    "test": "scan_list_test.txt",
}
"""The scan list a DTU data folder may carry per split (one scan name or number per line)."""

TRAIN_SUFFIX = "_train"


def dtu_scan_name(scan: int | str) -> str:
    """DTU scan number -> name: ``24 -> "scan24"``; a name is returned unchanged."""
    if isinstance(scan, int):
        return f"scan{scan}"
    text = str(scan)
    return f"scan{int(text)}" if text.isdigit() else text


def _scan_number(name: str) -> str:
    """``"scan24" -> "24"`` (how ``data.*_scans`` takes it); another name is returned unchanged."""
    number = name.removeprefix("scan")
    return number if name.startswith("scan") and number.isdigit() else name


def _scan_sort_key(name: str) -> tuple[int, int | str]:
    number = _scan_number(name)
    return (0, int(number)) if number.isdigit() else (1, name)


def _rectified_folders(root: Path) -> list[str]:
    """The sub-folder names of ``root/Rectified`` (empty when it is missing)."""
    folder = root / "Rectified"
    try:
        return [p.name for p in folder.iterdir() if p.is_dir()]
    except OSError:
        return []


class _DTUCamerasLayout(Layout):
    """What both DTU layouts share: one ``Cameras/`` folder for every scan and ``rect_*`` image names."""

    option, title, expected, rank = "dtu", "DTU", "Cameras/pair.txt and Rectified/<scan>/", 0

    @staticmethod
    def _is_root(folder: Path) -> bool:
        return (folder / "Cameras" / "pair.txt").is_file() and (folder / "Rectified").is_dir()

    @classmethod
    def roots_at(cls, folder: Path, children: Sequence[Path]) -> list[Path]:
        return [folder] if cls._is_root(folder) else []

    @classmethod
    def roots_within(cls, children: Sequence[Path]) -> list[Path]:
        # e.g. dtu-train-128/ and dtu-test-1200/ side by side
        return [child for child in children if cls._is_root(child)]

    def pair_file(self, scan: str) -> Path:
        return self.root / "Cameras" / "pair.txt"

    def camera_file(self, scan: str, view: int) -> Path:
        return self.root / "Cameras" / f"{view:08d}_cam.txt"

    def image_file(self, scan: str, view: int, light: int | None) -> Path:
        return self.scan_dir(scan) / f"rect_{view + 1:03d}_{light}_r5000.png"

    def scan_option(self, scan: str) -> str:
        return _scan_number(scan)


class DTUTrainLayout(_DTUCamerasLayout):
    """CVP-MVSNet ``dtu-train-128``: ``Cameras/{v:08d}_cam.txt`` (K at 160x128), ``Cameras/pair.txt``,
    ``Rectified/{scan}_train/rect_{v+1:03d}_{light}_r5000.png``, ``Depths/{scan}_train/depth_map_{v:04d}.pfm``."""

    def __init__(self, root: str | Path, lights: tuple[int, ...] = (0, 1, 2, 3, 4, 5, 6)) -> None:
        if not lights:
            raise ValueError("DTU training layout: the list of lights is empty")
        super().__init__(root, tuple(int(light) for light in lights))

    def scan_dir(self, scan: str) -> Path:
        return self.root / "Rectified" / f"{scan}{TRAIN_SUFFIX}"

    def depth_file(self, scan: str, view: int) -> Path | None:
        return self.root / "Depths" / f"{scan}{TRAIN_SUFFIX}" / f"depth_map_{view:04d}.pfm"

    def available_scans(self) -> list[str]:
        """The scans of ``Rectified/<scan>_train/``, in scan order."""
        names = [
            n.removesuffix(TRAIN_SUFFIX) for n in _rectified_folders(self.root) if n.endswith(TRAIN_SUFFIX)
        ]
        return sorted(names, key=_scan_sort_key)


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

    def available_scans(self) -> list[str]:
        """The scans of ``Rectified/<scan>/`` (training folders ``<scan>_train`` excluded), in scan order."""
        names = [n for n in _rectified_folders(self.root) if not n.endswith(TRAIN_SUFFIX)]
        return sorted(names, key=_scan_sort_key)


def is_evaluation_folder(root: Path) -> bool:
    """Whether ``root`` is a DTU evaluation folder only: ``Rectified/`` holds scan folders, but none of the
    training layout (``<scan>_train``)."""
    folders = _rectified_folders(root)
    return bool(folders) and not any(name.endswith(TRAIN_SUFFIX) for name in folders)


STANDARD_SPLIT = "the standard MVSNet split"
_STANDARD_SCANS = {"train": DTU_TRAIN_SCANS, "val": DTU_VAL_SCANS, "test": DTU_TEST_SCANS}


class DTUDataModule(MVSDataModule):
    """DTU: training / validation from the CVP-MVSNet ``dtu-train-128`` layout at ``train_root``
    (default ``root``), test from the ``dtu-test-1200`` layout at ``test_root`` (default ``root``).

    Args (beyond :class:`MVSDataModule`):
        train_scans, val_scans, test_scans: DTU scan numbers (or names); None: the split's scan list in
            its data folder (:data:`SCAN_LIST_FILES`) where there is one, else the standard split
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
        self.explicit = {
            split: None if scans is None else [dtu_scan_name(s) for s in scans]
            for split, scans in (("train", train_scans), ("val", val_scans), ("test", test_scans))
        }
        self.lights = {
            "train": tuple(train_lights),
            "val": tuple(val_lights if val_lights is not None else train_lights),
        }
        self.test_light = int(test_light)

    def _root_key(self, split: str) -> str:
        """The config key of ``split``'s data folder: ``test_root`` / ``train_root`` where set, else ``root``."""
        key = "test_root" if split == "test" else "train_root"
        return key if getattr(self, key) is not None else "root"

    def _root_of(self, split: str) -> Path:
        """``test_root`` for the test split, ``train_root`` for the others; ``root`` where that is None."""
        return self._require_root(self._root_key(split))

    def scan_source(self, split: str) -> tuple[list[str], str]:
        """(scan names of ``split``, where they come from): ``data.<split>_scans``, the scan list file in
        the split's data folder, or :data:`STANDARD_SPLIT`. Raises :class:`DataFormatError` for a scan
        list that cannot be read or is empty."""
        explicit = self.explicit[split]
        if explicit is not None:
            return list(explicit), f"data.{split}_scans"
        root = getattr(self, self._root_key(split))
        path = Path(root).expanduser() / SCAN_LIST_FILES[split] if root is not None else None
        if path is None or not path.is_file():
            return [dtu_scan_name(s) for s in _STANDARD_SCANS[split]], STANDARD_SPLIT
        try:
            names = read_scan_list(path)
        except DataFormatError as err:
            err.hint = (
                f"write one scan per line (e.g. scan24), or name the scans instead: data.{split}_scans=[24]"
            )
            raise
        return [dtu_scan_name(name) for name in names], str(path)

    @property
    def scans(self) -> dict[str, list[str]]:
        """Scan names per split (:meth:`scan_source`)."""
        return {split: self.scan_source(split)[0] for split in SPLITS}

    def _scan_origin(self, split: str) -> str | None:
        return self.scan_source(split)[1]

    def _refuse_evaluation_folder(self, split: str, root: Path) -> None:
        """Raise :class:`ConfigError` when ``split`` (train or val) would read an evaluation-only folder."""
        if not is_evaluation_folder(root):
            return
        key = f"data.{self._root_key(split)}"
        found = DTUTestLayout(root).available_scans()
        shown = ", ".join(f"Rectified/{name}/" for name in found[:3]) + (", ..." if len(found) > 3 else "")
        command = "train=false"
        test_scans, origin = self.scan_source("test")
        test_root = getattr(self, self._root_key("test"))
        test_found = DTUTestLayout(Path(test_root)).available_scans() if test_root is not None else found
        if origin == STANDARD_SPLIT and not set(test_scans) <= set(test_found):
            command += f" data.test_scans=[{','.join(_scan_number(n) for n in test_found)}]"
            where = ""
        elif origin == STANDARD_SPLIT:
            where = " (the standard test scans)"
        else:
            where = f" (the test scans of {origin}: {', '.join(test_scans[:6])})"
        raise ConfigError(
            f"{key}={root} is a DTU evaluation folder (dtu-test-1200 layout: {shown} without the "
            f"Rectified/<scan>_train/ and Depths/<scan>_train/ folders of the training layout), so it "
            f"cannot be used for {'training' if split == 'train' else 'validation'}: evaluate on it with "
            f"`{command}`{where}, or train from a dtu-train-128 folder with data.train_root=DIR"
        )

    def _source(self, split: str) -> tuple[Layout, list[str], DepthPolicy]:
        if split == "test":
            test_layout = DTUTestLayout(self._root_of("test"), self.test_light)
            return test_layout, self.scan_source("test")[0], "optional"
        root = self._root_of(split)
        self._refuse_evaluation_folder(split, root)
        layout = DTUTrainLayout(root, tuple(int(x) for x in self.lights[split]))
        return layout, self.scan_source(split)[0], "required"
