"""One generic MVS dataset that every layout feeds.

Its samples are indexed and every file they need is checked when it is built
(:class:`~mscvp_lit.data.samples.SampleIndex`: ``validate`` quick | full, ``on_bad_sample`` error | skip).
Problems that only show when a sample is loaded (pixel payloads after ``quick``) raise
:class:`DataFormatError` naming the file, or in skip mode replace the sample by the next good one, with a
warning naming the file.

Items follow :class:`mscvp_lit.types.MVSBatch` without the batch dimension (``V`` views, reference first)::

    images      [V, 3, H, W] float32 RGB in [0, 1]
    intrinsics  [V, 3, 3] float32 (K at the output size)
    extrinsics  [V, 4, 4] float32 world-to-camera
    depth_min   [] float64, depth_max [] float64 (from the reference camera file)
    depth       [H, W] float32 (0 = unknown), mask [H, W] bool (depth > 0)    -- when there is GT depth
    scan        str
    view_ids    [V] int64
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch.utils.data import Dataset

from mscvp_lit.errors import DataFormatError
from mscvp_lit.formats import DTU_NUM_DEPTH_PLANES, read_image, read_pfm

from .file_checks import check_depth_values
from .samples import (
    BadSampleWarning,
    DepthPolicy,
    OnBadSample,
    Sample,
    SampleIndex,
    Validation,
)
from .transforms import SizeFit, ViewTransform

if TYPE_CHECKING:
    from .layout import Layout


class MVSDataset(Dataset):
    """Reference + sources samples of ``scans`` read through ``layout``.

    Args:
        layout: where the files are.
        scans: scan names (non-empty).
        num_views: views per sample, reference included (>= 2).
        transform: resize / crop applied to every view (K kept consistent).
        depth: ``required`` (training), ``optional`` (used when every reference has a depth map) or ``none``.
        depth_num_planes: depth_max = depth_min + depth_num_planes * depth_interval for 2-number depth lines.
        on_bad_sample: ``error`` or ``skip`` (with a warning).
        validate: ``quick`` or ``full`` (see :mod:`mscvp_lit.data.samples`).
        num_threads: threads for validation (default: CPU count).
        name: used in messages (e.g. "train").
        config_prefix: the config prefix of this split's settings, named in hints (``data.train_``:
            ``data.train_views``, ``data.train_crop``); None: the argument names (``num_views``).
        scan_origin: where ``scans`` came from, named in hints (a config key, a scan list file), or None.
    """

    def __init__(
        self,
        layout: Layout,
        scans: Sequence[str],
        num_views: int,
        transform: ViewTransform | None = None,
        depth: DepthPolicy = "required",
        depth_num_planes: int = DTU_NUM_DEPTH_PLANES,
        on_bad_sample: OnBadSample = "error",
        validate: Validation = "full",
        num_threads: int | None = None,
        name: str = "dataset",
        config_prefix: str | None = None,
        scan_origin: str | None = None,
    ) -> None:
        super().__init__()
        if on_bad_sample not in ("error", "skip"):
            raise ValueError(f"on_bad_sample must be 'error' or 'skip', got {on_bad_sample!r}")
        if validate not in ("quick", "full"):
            raise ValueError(f"validate must be 'quick' or 'full', got {validate!r}")
        if depth not in ("required", "optional", "none"):
            raise ValueError(f"depth must be 'required', 'optional' or 'none', got {depth!r}")
        if num_views < 2:
            key = f"{config_prefix}views" if config_prefix is not None else "num_views"
            raise ValueError(
                f"{name}: {key}={num_views} is too few: a sample is a reference view and at least one "
                f"source view, so {key} must be >= 2"
            )
        if not scans:
            raise ValueError(f"{name}: the scan list is empty (layout {layout.describe()})")
        if depth_num_planes <= 0:
            raise ValueError(f"depth_num_planes must be positive, got {depth_num_planes}")
        self.layout = layout
        self.num_views = int(num_views)
        self.transform = transform or ViewTransform()
        self.depth_num_planes = int(depth_num_planes)
        self.on_bad_sample: OnBadSample = on_bad_sample
        self.validate: Validation = validate
        self.name = name
        self._load_failures: set[int] = set()
        index = SampleIndex(
            layout,
            scans,
            self.num_views,
            self.transform,
            depth,
            on_bad_sample,
            validate,
            num_threads or os.cpu_count() or 1,
            name,
            config_prefix,
            scan_origin,
        )
        self._pairs = index.pairs
        self._cameras = index.cameras
        self._image_sizes = index.image_sizes
        self.problems: list[tuple[DataFormatError, int]] = index.problems
        """(problem, number of samples skipped for it) found while building."""
        self.samples: list[Sample] = index.samples
        self.has_depth: bool = index.has_depth

    # ----------------------------------------------------------------------------------------- access

    @property
    def scans(self) -> list[str]:
        """The scans that have samples, in configuration order."""
        return list(dict.fromkeys(s.scan for s in self.samples))

    def pairs(self, scan: str) -> dict[int, list[int]]:
        """View id -> source view ids, best first, from the scan's pair.txt (all of them)."""
        if scan not in self._pairs:
            raise KeyError(f"{self.name}: unknown scan {scan!r}; scans: {self.scans}")
        return {ref: list(srcs) for ref, srcs in self._pairs[scan].items()}

    def reference_views(self, scan: str) -> list[int]:
        """The reference view ids of ``scan`` this dataset visits, in pair.txt order."""
        return list(dict.fromkeys(s.view_ids[0] for s in self.samples if s.scan == scan))

    def camera(self, scan: str, view: int, light: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(K [3, 3], world-to-camera [4, 4]) of a view at this dataset's output size."""
        cam = self._cameras[self.layout.camera_file(scan, view)]
        light = self.layout.lights[0] if light is None else light
        height, width = self._image_sizes[self.layout.image_file(scan, view, light)]
        return self.transform.intrinsics(cam.intrinsic, height, width), cam.extrinsic.copy()

    def output_sizes(self) -> set[tuple[int, int]]:
        """The (height, width) of the samples after the transform (one size unless the scans differ)."""
        sizes = set()
        for sample in self.samples:
            path = self.layout.image_file(sample.scan, sample.view_ids[0], sample.light)
            sizes.add(self.transform.output_size(*self._image_sizes[path]))
        return sizes

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, index: int) -> dict[str, Any]:
        if self.on_bad_sample == "error":
            return self._load(index)
        # skip mode: a sample whose files fail to load is replaced by the next one that loads
        for offset in range(len(self.samples)):
            candidate = (index + offset) % len(self.samples)
            if candidate in self._load_failures:
                continue
            try:
                return self._load(candidate)
            except DataFormatError as err:
                self._load_failures.add(candidate)
                sample = self.samples[candidate]
                warnings.warn(
                    f"{self.name}: skipping sample {sample.scan}/view{sample.view_ids[0]}: {err}",
                    BadSampleWarning,
                    stacklevel=2,
                )
        raise DataFormatError(
            self.layout.root, f"{self.name}: none of the {len(self.samples)} samples could be loaded"
        )

    def _load(self, index: int) -> dict[str, Any]:
        sample = self.samples[index]
        images, intrinsics, extrinsics = [], [], []
        ref_size: tuple[int, int] | None = None
        for view in sample.view_ids:
            path = self.layout.image_file(sample.scan, view, sample.light)
            image = read_image(path)
            expected = self._image_sizes[path]
            if image.shape[:2] != expected:
                raise DataFormatError(
                    path, f"image is {image.shape[1]}x{image.shape[0]}, expected {expected[1]}x{expected[0]}"
                )
            camera = self._cameras[self.layout.camera_file(sample.scan, view)]
            intrinsic = camera.intrinsic
            if ref_size is None:
                ref_size = expected
            elif expected != ref_size:  # a source view of another size: to the reference's size first
                fit = SizeFit.create(*expected, ref_size)
                image, intrinsic = fit.image(image), fit.intrinsics(intrinsic)
            intrinsics.append(self.transform.intrinsics(intrinsic, *image.shape[:2]))
            images.append(self.transform.image(image))
            extrinsics.append(camera.extrinsic)
        ref_camera = self._cameras[self.layout.camera_file(sample.scan, sample.view_ids[0])]
        depth_min, depth_max = ref_camera.depth_range(self.depth_num_planes)
        item: dict[str, Any] = {
            "images": torch.from_numpy(np.stack(images).transpose(0, 3, 1, 2).copy()),
            "intrinsics": torch.from_numpy(np.stack(intrinsics).astype(np.float32)),
            "extrinsics": torch.from_numpy(np.stack(extrinsics).astype(np.float32)),
            "depth_min": torch.tensor(depth_min, dtype=torch.float64),
            "depth_max": torch.tensor(depth_max, dtype=torch.float64),
        }
        if self.has_depth:
            depth_path = self.layout.depth_file(sample.scan, sample.view_ids[0])
            assert depth_path is not None
            depth = read_pfm(depth_path)
            ref_size = self._image_sizes[
                self.layout.image_file(sample.scan, sample.view_ids[0], sample.light)
            ]
            if depth.shape != ref_size:
                raise DataFormatError(
                    depth_path, f"depth map is {depth.shape[::-1]} (WxH), its image {ref_size[::-1]}"
                )
            check_depth_values(depth_path, depth)
            depth = self.transform.depth(depth)
            item["depth"] = torch.from_numpy(depth)
            item["mask"] = torch.from_numpy(depth > 0)
        item["scan"] = sample.scan
        item["view_ids"] = torch.tensor(sample.view_ids, dtype=torch.int64)
        return item
