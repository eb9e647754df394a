"""What every dataset shares: the on-disk :class:`Layout` (file names, :mod:`mscvp_lit.data.layout`) and
the :class:`MVSDataModule`
(splits, loaders, and the checks of its own settings and roots that the config pre-flight calls).

A dataset is one module under :mod:`mscvp_lit.data.datasets`: its layout, its DataModule (subclass
:class:`MVSDataModule`, implement ``_source``) and its splits. Every DataModule yields batches that follow
:class:`mscvp_lit.types.MVSBatch` exactly::

    images      [B, V, 3, H, W] float32 RGB in [0, 1], reference first, sources in pair.txt order
    intrinsics  [B, V, 3, 3] float32, K at the size of ``images``
    extrinsics  [B, V, 4, 4] float32, world-to-camera
    depth_min   [B] float64, depth_max [B] float64 (per sample, from the reference camera file)
    depth       [B, H, W] float32, mask [B, H, W] bool   (only where the split has ground-truth depth)
    scan        list[str] (B names), view_ids [B, V] int64

After ``setup`` the splits are ``train_dataset``, ``val_dataset`` and ``test_dataset``
(:class:`~mscvp_lit.data.dataset.MVSDataset`); the test dataset answers ``pairs(scan)``,
``reference_views(scan)`` and ``scans``. ``dtu_gt_root`` is the DTU point-cloud ground truth folder
(``Points/``, ``ObsMask/``) or None.

View ids always come from the scan's pair.txt, never from counting files, so non-contiguous ids work and
BlendedMVS ``*_masked.jpg`` images are never picked up.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar

import lightning as L
from torch.utils.data import DataLoader

from mscvp_lit.formats import DTU_NUM_DEPTH_PLANES

from .dataset import MVSDataset
from .layout import Layout
from .samples import DepthPolicy, OnBadSample, Validation
from .transforms import ViewTransform

SPLITS = ("train", "val", "test")
MIN_VIEWS = 2
"""Views per sample at least: the reference and one source."""
__all__ = [
    "MIN_VIEWS",
    "SPLITS",
    "Layout",
    "MVSDataModule",
    "folder_problem",
    "loader_problems",
    "node_value",
    "views_problems",
]


def _positive_int_problem(key: str, value: Any) -> str | None:
    if value is None or (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
        return None
    return f"{key}={value} must be a positive integer"


def loader_problems(
    batch_size: Any, val_batch_size: Any = None, test_batch_size: Any = None, num_workers: Any = 0
) -> list[str]:
    """What is wrong with a DataModule's loader settings (one line each; empty when nothing is).

    :class:`MVSDataModule` raises them at construction; the config pre-flight lists them with the rest.
    """
    problems = [
        _positive_int_problem(f"data.{key}", value)
        for key, value in (
            ("batch_size", batch_size),
            ("val_batch_size", val_batch_size),
            ("test_batch_size", test_batch_size),
        )
    ]
    if not isinstance(num_workers, int) or num_workers < 0:
        problems.append(f"num_workers must be >= 0, got {num_workers}")
    return [problem for problem in problems if problem]


def views_problems(train_views: Any = 3, val_views: Any = 3, test_views: Any = 5) -> list[str]:
    """What is wrong with the views per sample of each split (one line each; empty when nothing is): a
    sample is a reference view and at least one source, so each must be an integer >= 2."""
    problems = []
    for split, value in (("train", train_views), ("val", val_views), ("test", test_views)):
        if value is None or (isinstance(value, int) and not isinstance(value, bool) and value >= MIN_VIEWS):
            continue
        problems.append(
            f"data.{split}_views={value} is too few: a sample is a reference view and at least one source "
            f"view, so data.{split}_views must be an integer >= {MIN_VIEWS} (e.g. data.{split}_views={MIN_VIEWS})"
        )
    return problems


def folder_problem(key: str, value: str | Path | None) -> str | None:
    """What is wrong with the data folder ``key=value`` (not set, missing, not a folder), or None.

    The config pre-flight (:meth:`MVSDataModule.root_problems`) and the DataModule's setup both ask it.
    """
    if value is None:
        return f"{key} is not set: point it at the dataset, e.g. {key}=/path/to/the/dataset"
    path = Path(str(value)).expanduser()
    if not path.exists():
        return f"{key}={value} does not exist"
    return None if path.is_dir() else f"{key}={value} is not a folder"


def node_value(node: Mapping[str, Any], key: str) -> Any:
    """``node[key]``, or None where it is not set or cannot be resolved."""
    try:
        return node.get(key)
    except Exception:  # an interpolation that cannot be resolved: the key's own check reports it
        return None


class MVSDataModule(L.LightningDataModule):
    """Shared DataModule logic; subclasses say which layout and scans each split reads (``_source``).

    Class attributes a dataset sets: ``option`` (its ``data=`` name, ``conf/data/<option>.yaml``) and
    ``root_keys`` (the config keys of its data folders; ``root`` by default). :meth:`config_problems` is
    what the config pre-flight asks of the class before building it.

    Args:
        root: dataset folder (required by the real datasets).
        dtu_gt_root: DTU point-cloud ground truth (``Points/stl``, ``ObsMask``), or None.
        batch_size: training batch size; ``val_batch_size`` (default: batch_size), ``test_batch_size``.
        num_workers, pin_memory, persistent_workers: DataLoader settings (persistent only with workers).
        train_views, val_views, test_views: views per sample, reference included (3 = 1 ref + 2 sources).
        {train,val,test}_resize: [H, W] to resize every view to, or None.
        {train,val,test}_crop: [H, W] to crop (after the resize) at ``crop_mode`` (top_left | center).
        image_interpolation: nearest | linear | area | cubic (depth maps always use nearest).
        intrinsics_convention: how K follows a resize, ``scale`` (rows 0-1 x the size ratio, the
            released loaders') | ``pixel_centres`` (``data.transforms``).
        depth_num_planes: depth_max = depth_min + planes * interval for DTU 2-number depth lines.
        on_bad_sample: error | skip (skip warns and drops the samples that need a broken file).
        validate: quick | full (how deeply files are checked at setup).
        shuffle: shuffle the training set.
    """

    option: ClassVar[str | None] = None
    root_keys: ClassVar[tuple[str, ...]] = ("root",)

    def __init__(
        self,
        root: str | Path | None = None,
        dtu_gt_root: str | Path | None = None,
        batch_size: int = 1,
        val_batch_size: int | None = None,
        test_batch_size: int = 1,
        num_workers: int = 0,
        pin_memory: bool = False,
        persistent_workers: bool = False,
        train_views: int = 3,
        val_views: int = 3,
        test_views: int = 5,
        train_resize: Sequence[int] | None = None,
        train_crop: Sequence[int] | None = None,
        val_resize: Sequence[int] | None = None,
        val_crop: Sequence[int] | None = None,
        test_resize: Sequence[int] | None = None,
        test_crop: Sequence[int] | None = None,
        crop_mode: str = "top_left",
        image_interpolation: str = "linear",
        intrinsics_convention: str = "scale",
        depth_num_planes: int = DTU_NUM_DEPTH_PLANES,
        on_bad_sample: OnBadSample = "error",
        validate: Validation = "full",
        shuffle: bool = True,
    ) -> None:
        super().__init__()
        problems = loader_problems(batch_size, val_batch_size, test_batch_size, num_workers)
        problems += views_problems(train_views, val_views, test_views)
        if problems:
            raise ValueError("; ".join(problems))
        self.root = Path(root) if root is not None else None
        self.dtu_gt_root = Path(dtu_gt_root) if dtu_gt_root is not None else None
        self.batch_sizes = {"train": batch_size, "val": val_batch_size or batch_size, "test": test_batch_size}
        self.num_workers = num_workers
        self.pin_memory = pin_memory
        self.persistent_workers = persistent_workers
        self.num_views = {"train": int(train_views), "val": int(val_views), "test": int(test_views)}
        self.transforms = {
            split: ViewTransform.create(resize, crop, crop_mode, image_interpolation, intrinsics_convention)
            for split, resize, crop in (
                ("train", train_resize, train_crop),
                ("val", val_resize, val_crop),
                ("test", test_resize, test_crop),
            )
        }
        self.depth_num_planes = depth_num_planes
        self.on_bad_sample: OnBadSample = on_bad_sample
        self.validate: Validation = validate
        self.shuffle = shuffle
        self.train_dataset: MVSDataset | None = None
        self.val_dataset: MVSDataset | None = None
        self.test_dataset: MVSDataset | None = None

    # ------------------------------------------------------------------------ config pre-flight

    @classmethod
    def config_problems(cls, node: Mapping[str, Any], cache_dir: Path | None) -> list[str]:
        """What is wrong with the ``data`` config ``node`` of this class, found without building it
        (one line each): :meth:`root_problems`, the loader settings, the views per sample."""
        loader = loader_problems(
            node_value(node, "batch_size"),
            node_value(node, "val_batch_size"),
            node_value(node, "test_batch_size"),
            node_value(node, "num_workers") or 0,
        )
        views = views_problems(*(node_value(node, f"{split}_views") for split in SPLITS))
        return cls.root_problems(node, cache_dir) + loader + views

    @classmethod
    def root_problems(cls, node: Mapping[str, Any], cache_dir: Path | None) -> list[str]:
        """Data folders (``root_keys``, else ``root``; ``dtu_gt_root``) that are not set or do not exist,
        and a root in another dataset's layout than this one's (``detect``)."""
        from .detect import root_problem

        given = {key: node_value(node, key) for key in cls.root_keys}
        roots = {key: value for key, value in given.items() if value is not None} or {
            "root": node_value(node, "root")
        }
        found = (
            root_problem(cls.option or "", f"data.{key}", Path(str(value)).expanduser())
            for key, value in roots.items()
            if value is not None
        )
        problems = [problem for problem in found if problem]
        problems += [
            problem for key, value in roots.items() if (problem := folder_problem(f"data.{key}", value))
        ]
        gt_root = node_value(node, "dtu_gt_root")
        if gt_root is not None and not Path(str(gt_root)).expanduser().exists():
            problems.append(f"data.dtu_gt_root={gt_root} does not exist")
        return problems

    # ------------------------------------------------------------------------------- to override

    def _source(self, split: str) -> tuple[Layout, list[str], DepthPolicy]:
        """(layout, scan names, depth policy) of ``split``."""
        raise NotImplementedError

    def _scan_origin(self, split: str) -> str | None:
        """Where ``split``'s scan names come from, for hints (a config key, a scan list file), or None:
        the split's ``data.<split>_scans`` key."""
        return None

    def _require_root(self, key: str = "root") -> Path:
        """The data folder ``self.<key>`` (``root``, or a split's own root such as ``train_root``);
        raises when it is not set or is not a folder (:func:`folder_problem`)."""
        value = getattr(self, key)
        problem = folder_problem(f"data.{key}", value)
        if problem is not None:
            error = ValueError if value is None else FileNotFoundError
            raise error(f"{type(self).__name__}: {problem}")
        return Path(value)

    # --------------------------------------------------------------------------------- lightning

    def build_dataset(self, split: str) -> MVSDataset:
        """Build (and validate) the dataset of ``split`` (train | val | test)."""
        if split not in SPLITS:
            raise ValueError(f"unknown split {split!r}; choose from {SPLITS}")
        layout, scans, depth = self._source(split)
        return MVSDataset(
            layout,
            scans,
            num_views=self.num_views[split],
            transform=self.transforms[split],
            depth=depth,
            depth_num_planes=self.depth_num_planes,
            on_bad_sample=self.on_bad_sample,
            validate=self.validate,
            name=f"{type(self).__name__}.{split}",
            config_prefix=f"data.{split}_",
            scan_origin=self._scan_origin(split),
        )

    def setup(self, stage: str | None = None) -> None:
        wanted = {"fit": ("train", "val"), "validate": ("val",), "test": ("test",), "predict": ("test",)}
        for split in wanted.get(stage, SPLITS) if stage is not None else SPLITS:
            if getattr(self, f"{split}_dataset") is None:
                setattr(self, f"{split}_dataset", self.build_dataset(split))

    def _loader(self, split: str) -> DataLoader:
        dataset = getattr(self, f"{split}_dataset")
        if dataset is None:
            raise RuntimeError(
                f"{type(self).__name__}: call setup() before asking for the {split} dataloader"
            )
        return DataLoader(
            dataset,
            batch_size=self.batch_sizes[split],
            shuffle=self.shuffle and split == "train",
            num_workers=self.num_workers,
            pin_memory=self.pin_memory,
            persistent_workers=self.persistent_workers and self.num_workers > 0,
        )

    def train_dataloader(self) -> DataLoader:
        return self._loader("train")

    def val_dataloader(self) -> DataLoader:
        return self._loader("val")

    def test_dataloader(self) -> DataLoader:
        return self._loader("test")

    def predict_dataloader(self) -> DataLoader:
        return self._loader("test")
