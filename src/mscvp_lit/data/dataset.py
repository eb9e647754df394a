"""One generic MVS dataset that every layout feeds.

A sample is one reference view and its ``num_views - 1`` best sources in ``pair.txt`` order, under one
lighting condition. Every file a sample needs is checked when the dataset is built:

* ``validate="quick"``: files exist; cameras, pair files and PFM headers parse; image and depth sizes
  (from the PNG/JPEG/PFM headers) agree; K fits the image; the crop fits.

A source view of another size than its reference is first brought to the reference's size
(:class:`~mscvp_lit.data.transforms.SizeFit`: resized with K scaled per axis, or, where the aspect ratios
differ, scaled to cover it and centre-cropped), then transformed like the reference. Only a fit that
would crop away more than half of the source is refused.
* ``validate="full"``: also decodes every image and depth map (corrupt pixels, NaN / inf / negative
  depth).

A problem raises :class:`DataFormatError` naming the file and what is wrong (``on_bad_sample="error"``),
or (``"skip"``) drops the samples that need that file with a :class:`BadSampleWarning` naming it. The
same holds for problems that only show when a sample is loaded (pixel payloads after ``quick``): in skip
mode the sample is replaced by the next good one, with a warning naming the file.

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

import logging
import os
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from torch.utils.data import Dataset

from .io import (
    DTU_NUM_DEPTH_PLANES,
    CameraFile,
    DataFormatError,
    pair_line_numbers,
    read_cam_file,
    read_image,
    read_image_size,
    read_pair_file,
    read_pfm,
    read_pfm_header,
)
from .layouts import Layout
from .transforms import SizeFit, ViewTransform

log = logging.getLogger(__name__)

OnBadSample = Literal["error", "skip"]
Validation = Literal["quick", "full"]
DepthPolicy = Literal["required", "optional", "none"]
MAX_WARNINGS = 20
# a source view of another size is refused when fitting it to its reference would crop away more than this
MIN_KEPT_FRACTION = 0.5


class BadSampleWarning(UserWarning):
    """Samples were skipped because a file they need is missing or broken (``on_bad_sample: skip``)."""


@dataclass(frozen=True)
class Sample:
    """One item: ``view_ids[0]`` is the reference, the rest its sources best first."""

    scan: str
    light: int | None
    view_ids: tuple[int, ...]


def check_depth_values(path: Path, depth: np.ndarray) -> None:
    """Raise :class:`DataFormatError` when a depth map holds NaN, inf or negative values."""
    bad = ~np.isfinite(depth)
    if bad.any():
        raise DataFormatError(path, f"depth map holds {int(bad.sum())} NaN/inf values")
    negative = depth < 0
    if negative.any():
        raise DataFormatError(
            path, f"depth map holds {int(negative.sum())} negative values (min {depth.min()})"
        )


def _check_image(path: Path, full: bool) -> tuple[int, int]:
    if not path.is_file():
        raise DataFormatError(path, "image file does not exist")
    if full:
        return read_image(path).shape[:2]
    return read_image_size(path)


def _check_depth(path: Path, full: bool) -> tuple[int, int]:
    if not path.is_file():
        raise DataFormatError(path, "depth map does not exist")
    if full:
        depth = read_pfm(path)
        if depth.ndim != 2:
            raise DataFormatError(path, f"depth map must have 1 channel, found {depth.shape[2]}")
        check_depth_values(path, depth)
        return depth.shape
    height, width, channels = read_pfm_header(path)
    if channels != 1:
        raise DataFormatError(path, f"depth map must have 1 channel (Pf), found {channels} (PF)")
    return height, width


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
        validate: ``quick`` or ``full`` (see the module docstring).
        num_threads: threads for validation (default: CPU count).
        name: used in messages (e.g. "train").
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
    ) -> None:
        super().__init__()
        if on_bad_sample not in ("error", "skip"):
            raise ValueError(f"on_bad_sample must be 'error' or 'skip', got {on_bad_sample!r}")
        if validate not in ("quick", "full"):
            raise ValueError(f"validate must be 'quick' or 'full', got {validate!r}")
        if depth not in ("required", "optional", "none"):
            raise ValueError(f"depth must be 'required', 'optional' or 'none', got {depth!r}")
        if num_views < 2:
            raise ValueError(f"{name}: num_views must be >= 2 (reference + sources), got {num_views}")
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
        self._num_threads = num_threads or os.cpu_count() or 1
        self._pairs: dict[str, dict[int, list[int]]] = {}
        self._cameras: dict[Path, CameraFile] = {}
        self._image_sizes: dict[Path, tuple[int, int]] = {}
        self._camera_errors: dict[Path, DataFormatError] = {}
        self._problem_counts: dict[tuple[Path, str], tuple[DataFormatError, int]] = {}
        self._load_failures: set[int] = set()
        self.samples: list[Sample] = self._build(list(dict.fromkeys(str(s) for s in scans)), depth)
        self.has_depth: bool = self._has_depth

    @property
    def _views_key(self) -> str:
        """The config key of this split's views per sample, for hints (``name`` ends in the split)."""
        split = self.name.rsplit(".", 1)[-1]
        return f"data.{split}_views" if split in ("train", "val", "test") else "num_views"

    # --------------------------------------------------------------------------------------- building

    def _problem(self, err: DataFormatError, num_samples: int) -> None:
        """Raise (error mode) or record a problem that costs ``num_samples`` samples (skip mode)."""
        if self.on_bad_sample == "error":
            raise err
        key = (err.path, err.problem)
        previous = self._problem_counts.get(key, (err, 0))[1]
        self._problem_counts[key] = (err, previous + num_samples)

    def _build(self, scans: list[str], depth_policy: DepthPolicy) -> list[Sample]:
        candidates: list[Sample] = []
        for scan in scans:
            candidates += self._scan_candidates(scan)
        self._has_depth, candidates = self._decide_depth(candidates, depth_policy)
        samples = self._check_files(candidates)
        self._report()
        if not samples:
            raise DataFormatError(
                self.layout.root,
                f"{self.name}: no valid samples in scans {scans} ({self.layout.describe()})",
                hint="check the scan names (the data.*_scans or split list keys) and the warnings above",
            )
        log.info("%s: %d samples from %d scans", self.name, len(samples), len({s.scan for s in samples}))
        return samples

    def _scan_candidates(self, scan: str) -> list[Sample]:
        layout = self.layout
        if not layout.scan_dir(scan).is_dir():
            self._problem(DataFormatError(layout.scan_dir(scan), f"scan {scan!r}: folder does not exist"), 0)
            return []
        pair_path = layout.pair_file(scan)
        try:
            pairs = read_pair_file(pair_path)
        except DataFormatError as pair_error:
            self._problem(pair_error, 0)
            return []
        self._pairs[scan] = {ref: [src for src, _ in sources] for ref, sources in pairs.items()}
        lines = pair_line_numbers(pair_path)
        samples = []
        need = self.num_views - 1
        # the suggested view count must work for every reference view of the scan, not just this one
        fewest = min((len(sources) for sources in self._pairs[scan].values()), default=0)
        for ref, sources in self._pairs[scan].items():
            if len(sources) < need:
                too_few = DataFormatError(
                    pair_path,
                    f"scan {scan}: view {ref} has {len(sources)} source views, {need} needed",
                    lines[ref],
                    hint=f"use fewer views per sample ({self._views_key}={fewest + 1} or less: the fewest "
                    f"sources of a view in {pair_path.name} is {fewest}), or "
                    "set data.on_bad_sample=skip to leave out the reference views with too few sources",
                )
                self._problem(too_few, len(layout.lights))
                continue
            views = (ref, *sources[:need])
            bad_view = self._missing_view(scan, views, pair_path, lines[ref])
            if bad_view is not None:
                self._problem(bad_view, len(layout.lights))
                continue
            samples += [Sample(scan, light, views) for light in layout.lights]
        return samples

    def _missing_view(
        self, scan: str, views: tuple[int, ...], pair_path: Path, line: int
    ) -> DataFormatError | None:
        """A view named in pair.txt without a camera file, or whose camera file is broken."""
        for view in views:
            cam_path = self.layout.camera_file(scan, view)
            if cam_path in self._cameras:
                continue
            if cam_path in self._camera_errors:
                return self._camera_errors[cam_path]
            if not cam_path.is_file():
                return DataFormatError(
                    pair_path,
                    f"scan {scan}: view {view} is named here but its camera file {cam_path} does not exist",
                    line,
                )
            try:
                self._cameras[cam_path] = read_cam_file(cam_path)
            except DataFormatError as err:
                self._camera_errors[cam_path] = err
                return err
        return None

    def _decide_depth(self, candidates: list[Sample], policy: DepthPolicy) -> tuple[bool, list[Sample]]:
        """Whether samples carry GT depth; drops (skip mode) samples of scans without the required depth."""
        if policy == "none":
            return False, candidates
        refs = {(s.scan, s.view_ids[0]) for s in candidates}
        missing = sorted({scan for scan, ref in refs if self.layout.depth_file(scan, ref) is None})
        if policy == "required":
            for scan in missing:
                count = sum(s.scan == scan for s in candidates)
                self._problem(
                    DataFormatError(
                        self.layout.scan_dir(scan),
                        f"scan {scan}: no ground-truth depth folder",
                        hint="training and validation need ground-truth depth: add it, list the scan for "
                        "testing only, or set data.on_bad_sample=skip to leave it out",
                    ),
                    count,
                )
            return True, [s for s in candidates if s.scan not in missing]
        if missing and len(missing) < len({scan for scan, _ in refs}):
            warnings.warn(
                f"{self.name}: scans {missing} have no ground-truth depth, so no sample of this set gets depth",
                BadSampleWarning,
                stacklevel=4,
            )
        return not missing, candidates

    def _check_files(self, candidates: list[Sample]) -> list[Sample]:
        full = self.validate == "full"
        image_paths = {self.layout.image_file(s.scan, v, s.light) for s in candidates for v in s.view_ids}
        depth_paths = set()
        if self._has_depth:
            depth_paths = {self.layout.depth_file(s.scan, s.view_ids[0]) for s in candidates}
        image_sizes = self._run_checks(sorted(image_paths), lambda p: _check_image(p, full))
        depth_sizes = self._run_checks(
            sorted(p for p in depth_paths if p is not None), lambda p: _check_depth(p, full)
        )
        kept = []
        for sample in candidates:
            err = self._sample_problem(sample, image_sizes, depth_sizes)
            if err is None:
                kept.append(sample)
            else:
                self._problem(err, 1)
        for path, size in image_sizes.items():
            if isinstance(size, tuple):
                self._image_sizes[path] = size
        return kept

    def _run_checks(
        self, paths: list[Path], check: Callable[[Path], tuple[int, int]]
    ) -> dict[Path, tuple[int, int] | DataFormatError]:
        def safe(path: Path) -> tuple[int, int] | DataFormatError:
            try:
                return check(path)
            except DataFormatError as err:
                return err

        if len(paths) < 64 or self._num_threads == 1:
            return {p: safe(p) for p in paths}
        with ThreadPoolExecutor(max_workers=self._num_threads) as pool:
            return dict(zip(paths, pool.map(safe, paths), strict=True))

    def _sample_problem(
        self,
        sample: Sample,
        image_sizes: dict[Path, tuple[int, int] | DataFormatError],
        depth_sizes: dict[Path, tuple[int, int] | DataFormatError],
    ) -> DataFormatError | None:
        sizes = []
        for view in sample.view_ids:
            path = self.layout.image_file(sample.scan, view, sample.light)
            size = image_sizes[path]
            if isinstance(size, DataFormatError):
                return size
            sizes.append(size)
            camera = self._cameras[self.layout.camera_file(sample.scan, view)]
            k = camera.intrinsic
            height, width = size
            if not (0 < k[0, 2] < width and 0 < k[1, 2] < height):
                return DataFormatError(
                    self.layout.camera_file(sample.scan, view),
                    f"principal point ({k[0, 2]:.1f}, {k[1, 2]:.1f}) lies outside the {width}x{height} image "
                    f"{path.name}: K is for a different image size",
                    hint="write K for the image's own size (scale its first two rows with the image), "
                    "or set data.on_bad_sample=skip",
                )
            try:
                self.transform.output_size(height, width)
            except ValueError as err:
                split = self._views_key.removesuffix("_views")
                return DataFormatError(
                    path, str(err), hint=f"make {split}_crop fit the image (or {split}_crop=null)"
                )
        ref_path = self.layout.image_file(sample.scan, sample.view_ids[0], sample.light)
        for view, size in zip(sample.view_ids[1:], sizes[1:], strict=True):
            if size == sizes[0]:
                continue
            fit = SizeFit.create(*size, sizes[0])
            if fit.kept_fraction < MIN_KEPT_FRACTION:
                path = self.layout.image_file(sample.scan, view, sample.light)
                return DataFormatError(
                    path,
                    f"source view {view} is {size[1]}x{size[0]}, its reference view {sample.view_ids[0]} "
                    f"({ref_path.name}) {sizes[0][1]}x{sizes[0][0]}: brought to the reference's size it "
                    f"would keep only {100 * fit.kept_fraction:.0f} % of its image (the aspect ratios differ)",
                    hint="write the scene's views in one orientation and aspect ratio (python -m "
                    "mscvp_lit.colmap writes one size per scene), or set data.on_bad_sample=skip to leave "
                    "out the samples that mix them",
                )
        if self._has_depth:
            depth_path = self.layout.depth_file(sample.scan, sample.view_ids[0])
            assert depth_path is not None
            size = depth_sizes[depth_path]
            if isinstance(size, DataFormatError):
                return size
            if size != sizes[0]:
                return DataFormatError(
                    depth_path,
                    f"depth map is {size[1]}x{size[0]} but its image {ref_path.name} is {sizes[0][1]}x{sizes[0][0]}",
                )
        return None

    def _report(self) -> None:
        problems = self.problems
        if not problems:
            return
        total = sum(n for _, n in problems)
        for err, count in problems[:MAX_WARNINGS]:
            warnings.warn(f"{self.name}: skipping {count} sample(s): {err}", BadSampleWarning, stacklevel=5)
        if len(problems) > MAX_WARNINGS:
            warnings.warn(
                f"{self.name}: {len(problems) - MAX_WARNINGS} more problems not shown",
                BadSampleWarning,
                stacklevel=5,
            )
        log.warning("%s: skipped %d sample(s) for %d problem(s)", self.name, total, len(problems))

    # ----------------------------------------------------------------------------------------- access

    @property
    def problems(self) -> list[tuple[DataFormatError, int]]:
        """(problem, number of samples skipped for it) found while building."""
        return list(self._problem_counts.values())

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
