"""LightningDataModules: DTU, BlendedMVS, generic MVSNet folders and the built-in synthetic scenes.

Every DataModule yields batches that follow :class:`mscvp_lit.types.MVSBatch` exactly::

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
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import lightning as L
from torch.utils.data import DataLoader

from .dataset import DepthPolicy, MVSDataset, OnBadSample, Validation
from .io import DTU_NUM_DEPTH_PLANES, DataFormatError, read_scan_list
from .layouts import BlendedMVSLayout, DTUTestLayout, DTUTrainLayout, Layout, MVSNetFolderLayout
from .splits import DTU_TEST_SCANS, DTU_TRAIN_SCANS, DTU_VAL_SCANS, dtu_scan_name
from .synthetic import SyntheticParams, ensure_generated, scan_name
from .synthetic.generate import GENERATOR_VERSION
from .transforms import ViewTransform

SPLITS = ("train", "val", "test")


def _size_or_none(value: Any) -> tuple[int, int] | None:
    return None if value is None else (int(value[0]), int(value[1]))


class MVSDataModule(L.LightningDataModule):
    """Shared DataModule logic; subclasses say which layout and scans each split reads (``_source``).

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
        if batch_size < 1 or test_batch_size < 1 or (val_batch_size is not None and val_batch_size < 1):
            raise ValueError(
                f"batch sizes must be >= 1, got {batch_size}, {val_batch_size}, {test_batch_size}"
            )
        if num_workers < 0:
            raise ValueError(f"num_workers must be >= 0, got {num_workers}")
        if on_bad_sample not in ("error", "skip"):
            raise ValueError(f"on_bad_sample must be 'error' or 'skip', got {on_bad_sample!r}")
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

    # ------------------------------------------------------------------------------- to override

    def _source(self, split: str) -> tuple[Layout, list[str], DepthPolicy]:
        """(layout, scan names, depth policy) of ``split``."""
        raise NotImplementedError

    def _require_root(self) -> Path:
        if self.root is None:
            raise ValueError(
                f"{type(self).__name__}: data.root is not set (pass data.root=/path/to/the/dataset)"
            )
        if not self.root.is_dir():
            raise FileNotFoundError(
                f"{type(self).__name__}: data.root {self.root} does not exist or is not a folder"
            )
        return self.root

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


def _names(scans: Sequence[int | str] | None, what: str) -> list[str]:
    if scans is None:
        raise ValueError(f"{what} is not set")
    return [dtu_scan_name(s) for s in scans]


class DTUDataModule(MVSDataModule):
    """DTU: training / validation from the CVP-MVSNet ``dtu-train-128`` layout at ``train_root``
    (default ``root``), test from the ``dtu-test-1200`` layout at ``test_root`` (default ``root``).

    Args (beyond :class:`MVSDataModule`):
        train_scans, val_scans, test_scans: DTU scan numbers (or names); None: the standard split
            (``mscvp_lit.data.splits``: 79 / 18 / 22 scans).
        train_lights: lights of the training samples (0-6); val_lights (default: train_lights).
        test_light: the light of the test images (3).
    """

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

    def _folder(self, explicit: Path | None) -> Path:
        if explicit is not None:
            if not explicit.is_dir():
                raise FileNotFoundError(
                    f"{type(self).__name__}: {explicit} does not exist or is not a folder"
                )
            return explicit
        return self._require_root()

    def _source(self, split: str) -> tuple[Layout, list[str], DepthPolicy]:
        if split == "test":
            return (
                DTUTestLayout(self._folder(self.test_root), self.test_light),
                self.scans["test"],
                "optional",
            )
        layout = DTUTrainLayout(self._folder(self.train_root), tuple(int(x) for x in self.lights[split]))
        return layout, self.scans[split], "required"


class BlendedMVSDataModule(MVSDataModule):
    """BlendedMVS low-res layout. Scans come from list files under ``root`` (``train_list``,
    ``val_list``, ``test_list``) unless given explicitly (``train_scans`` ...). Test depth is optional."""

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


class MVSNetFolderDataModule(MVSDataModule):
    """Generic MVSNet scene folder(s) (``images/``, ``cams/``, ``pair.txt``, optional ``depths/``).
    Each split reads ``{split}_scans`` or, when None, every scan found under ``root``."""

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


def synthetic_folder_name(
    num_train: int,
    num_val: int,
    num_test: int,
    views: int,
    lights: int,
    height: int,
    width: int,
    seed: int,
    layout: str,
) -> str:
    """The cache folder name of a synthetic data set: a readable key of every generation parameter.

    ``conf/data/synthetic.yaml`` calls it for ``dtu_gt_root`` (resolver ``mscvp_synthetic_folder``).
    """
    return f"g{GENERATOR_VERSION}_seed{seed}_{num_train}-{num_val}-{num_test}_{views}v{lights}l_{height}x{width}_{layout}"


class SyntheticDataModule(MVSDataModule):
    """Built-in synthetic scenes, generated on first use into ``root/<key of the parameters>`` (``root``
    is the cache folder; see :func:`synthetic_folder_name`). Scans ``scan1 ..`` are split in order into
    train / val / test. ``dtu_gt_root`` defaults to the generated DTU point-cloud ground truth.

    Args (beyond :class:`MVSDataModule`):
        num_train_scenes, num_val_scenes, num_test_scenes: scenes per split.
        num_views: cameras per scene (pair.txt lists the others best first).
        num_lights: lights of the training layout (light 3 is the test light).
        image_size: [H, W] of the generated images (K is written at that size).
        scene_seed: seed of the scene generator.
        layout: ``dtu`` (training layout for train/val, evaluation layout for test, with DTU point-cloud
            ground truth at ``dtu_gt_root``) or ``blendedmvs``.
        train_lights, val_lights: lights used by the training / validation samples (default: all / [3]).
    """

    def __init__(
        self,
        root: str | Path | None = None,
        num_train_scenes: int = 5,
        num_val_scenes: int = 1,
        num_test_scenes: int = 2,
        num_views: int = 10,
        num_lights: int = 7,
        image_size: Sequence[int] = (128, 160),
        scene_seed: int = 0,
        layout: str = "dtu",
        train_lights: Sequence[int] | None = None,
        val_lights: Sequence[int] | None = (3,),
        **kwargs: Any,
    ) -> None:
        super().__init__(root=root, **kwargs)
        if self.root is None:
            raise ValueError("SyntheticDataModule: root (the cache folder for generated scenes) is not set")
        if min(num_train_scenes, num_val_scenes, num_test_scenes) < 1:
            raise ValueError("SyntheticDataModule: every split needs at least one scene")
        if layout not in ("dtu", "blendedmvs"):
            raise ValueError(f"SyntheticDataModule: layout must be 'dtu' or 'blendedmvs', got {layout!r}")
        height, width = _size_or_none(image_size) or (128, 160)
        self.params = SyntheticParams(
            num_scenes=num_train_scenes + num_val_scenes + num_test_scenes,
            num_views=num_views,
            num_lights=num_lights,
            height=height,
            width=width,
            seed=scene_seed,
            layouts=(layout,),
        )
        self.layout = layout
        names = [scan_name(i) for i in range(self.params.num_scenes)]
        self.scans = {
            "train": names[:num_train_scenes],
            "val": names[num_train_scenes : num_train_scenes + num_val_scenes],
            "test": names[num_train_scenes + num_val_scenes :],
        }
        self.lights = {
            "train": tuple(train_lights) if train_lights is not None else tuple(range(num_lights)),
            "val": tuple(val_lights) if val_lights is not None else tuple(range(num_lights)),
        }
        for split, lights in self.lights.items():
            if any(not 0 <= int(light) < num_lights for light in lights):
                raise ValueError(
                    f"SyntheticDataModule: {split}_lights {list(lights)} outside 0..{num_lights - 1}"
                )
        self.folder_name = synthetic_folder_name(
            num_train_scenes,
            num_val_scenes,
            num_test_scenes,
            num_views,
            num_lights,
            height,
            width,
            scene_seed,
            layout,
        )
        self.data_dir = self.root / self.folder_name
        if self.dtu_gt_root is None:
            self.dtu_gt_root = self.data_dir / "dtu_gt"

    def prepare_data(self) -> None:
        ensure_generated(self.root, self.params, self.folder_name)  # type: ignore[arg-type]

    def _source(self, split: str) -> tuple[Layout, list[str], DepthPolicy]:
        ensure_generated(self.root, self.params, self.folder_name)  # type: ignore[arg-type]
        if self.layout == "blendedmvs":
            return BlendedMVSLayout(self.data_dir / "blendedmvs"), self.scans[split], "required"
        if split == "test":
            return DTUTestLayout(self.data_dir / "dtu_test"), self.scans["test"], "required"
        lights = tuple(int(x) for x in self.lights[split])
        return DTUTrainLayout(self.data_dir / "dtu_train", lights), self.scans[split], "required"
