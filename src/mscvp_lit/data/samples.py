"""Sample indexing and checking: which (reference, sources, light) samples a layout's scans give, and
whether every file each of them needs is there and sound.

A sample is one reference view and its ``num_views - 1`` best sources in ``pair.txt`` order, under one
lighting condition. :class:`SampleIndex` checks every file a sample needs when it is built:

* ``validate="quick"``: files exist; cameras, pair files and PFM headers parse; image and depth sizes
  (from the PNG/JPEG/PFM headers) agree; K fits the image; the crop fits.

A source view of another size than its reference is first brought to the reference's size
(:class:`~mscvp_lit.data.transforms.SizeFit`: resized with K scaled per axis, or, where the aspect ratios
differ, scaled to cover it and centre-cropped), then transformed like the reference. Only a fit that
would crop away more than half of the source is refused.
* ``validate="full"``: also decodes every image and depth map (corrupt pixels, NaN / inf / negative
  depth).

A problem raises :class:`DataFormatError` naming the file and what is wrong (``on_bad_sample="error"``),
or (``"skip"``) drops the samples that need that file with a :class:`BadSampleWarning` naming it. Scans
without a folder are named together in one error (or, skipped, one warning) that lists the scans the
layout holds; when no scan asked for has a folder, skipping cannot help and that error is raised.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from mscvp_lit.errors import DataFormatError
from mscvp_lit.formats import (
    CameraFile,
    pair_line_numbers,
    read_cam_file,
    read_pair_file,
)

from .file_checks import check_depth_file, check_image_file, principal_point_problem, source_size_problem
from .transforms import ViewTransform

if TYPE_CHECKING:
    from .layout import Layout

log = logging.getLogger(__name__)

OnBadSample = Literal["error", "skip"]
Validation = Literal["quick", "full"]
DepthPolicy = Literal["required", "optional", "none"]
MAX_WARNINGS = 20


class BadSampleWarning(UserWarning):
    """Samples were skipped because a file they need is missing or broken (``on_bad_sample: skip``)."""


@dataclass(frozen=True)
class Sample:
    """One item: ``view_ids[0]`` is the reference, the rest its sources best first."""

    scan: str
    light: int | None
    view_ids: tuple[int, ...]


class SampleIndex:
    """The checked samples of ``scans`` read through ``layout``, with what checking them read: the pair
    lists, the cameras and the image sizes. Built once by :class:`~mscvp_lit.data.dataset.MVSDataset`.

    Args:
        layout, scans, num_views, transform, depth, on_bad_sample, validate: as ``MVSDataset``.
        num_threads: threads for the file checks.
        name: used in messages (e.g. "train").
        config_prefix: the config prefix of this split's settings (``data.train_``: hints name
            ``data.train_views`` and ``data.train_crop``), or None (hints name ``num_views``).
        scan_origin: where ``scans`` came from, named in hints (``data.test_scans``, a scan list file),
            or None (the ``scans`` config key of the split).
    """

    def __init__(
        self,
        layout: Layout,
        scans: Sequence[str],
        num_views: int,
        transform: ViewTransform,
        depth: DepthPolicy,
        on_bad_sample: OnBadSample,
        validate: Validation,
        num_threads: int,
        name: str,
        config_prefix: str | None = None,
        scan_origin: str | None = None,
    ) -> None:
        self.layout = layout
        self.num_views = num_views
        self.transform = transform
        self.on_bad_sample: OnBadSample = on_bad_sample
        self.validate: Validation = validate
        self.name = name
        self.config_prefix = config_prefix
        self.scan_origin = scan_origin
        self._num_threads = num_threads
        self.pairs: dict[str, dict[int, list[int]]] = {}
        self.cameras: dict[Path, CameraFile] = {}
        self.image_sizes: dict[Path, tuple[int, int]] = {}
        self._camera_errors: dict[Path, DataFormatError] = {}
        self._problem_counts: dict[tuple[Path, str], tuple[DataFormatError, int]] = {}
        # problems that left out whole scans before their samples were counted: (problem, scans)
        self._scan_problems: dict[tuple[Path, str], tuple[DataFormatError, list[str]]] = {}
        self.has_depth = False
        self.samples: list[Sample] = self._build(list(dict.fromkeys(str(s) for s in scans)), depth)

    def _key(self, setting: str) -> str:
        """The config key of this split's ``setting`` (``views``, ``crop``), for hints."""
        return f"{self.config_prefix}{setting}" if self.config_prefix is not None else f"num_{setting}"

    @property
    def problems(self) -> list[tuple[DataFormatError, int]]:
        """(problem, number of samples skipped for it) found while building; 0 for a problem that left
        out whole scans before their samples were counted (a missing scan folder, a broken pair list)."""
        samples = list(self._problem_counts.values())
        return samples + [(err, 0) for err, _ in self._scan_problems.values()]

    def _problem(self, err: DataFormatError, num_samples: int) -> None:
        """Raise (error mode) or record a problem that costs ``num_samples`` samples (skip mode)."""
        if self.on_bad_sample == "error":
            raise err
        key = (err.path, err.problem)
        previous = self._problem_counts.get(key, (err, 0))[1]
        self._problem_counts[key] = (err, previous + num_samples)

    def _scan_problem(self, err: DataFormatError, scans: Sequence[str]) -> None:
        """Raise (error mode) or record a problem that leaves out the whole of ``scans`` (skip mode)."""
        if self.on_bad_sample == "error":
            raise err
        key = (err.path, err.problem)
        self._scan_problems.setdefault(key, (err, []))[1].extend(scans)

    def _scans_key(self) -> str:
        """The config key of this split's scans, for hints."""
        return f"{self.config_prefix}scans" if self.config_prefix is not None else "scans"

    def _present_scans(self, scans: list[str]) -> list[str]:
        """``scans`` that have a folder; those without one are one problem, raised even in skip mode when
        no scan is left."""
        missing = [scan for scan in scans if not self.layout.scan_dir(scan).is_dir()]
        if not missing:
            return scans
        present = [scan for scan in scans if scan not in missing]
        first = self.layout.scan_dir(missing[0])
        problem = f"scan {missing[0]!r}: folder does not exist"
        if len(missing) > 1:
            shown = ", ".join(missing[1:6]) + (", ..." if len(missing) > 6 else "")
            problem += f"; nor do those of {len(missing) - 1} more of the {len(scans)} scans ({shown})"
        key = self._scans_key()
        origin = self.scan_origin or key
        available = self.layout.available_scans() or []
        if available:
            names = ", ".join(available[:10]) + (", ..." if len(available) > 10 else "")
            example = ",".join(self.layout.scan_option(scan) for scan in available[:10])
            hint = (
                f"the scans come from {origin}, but {self.layout.root} holds {names}: name scans that are "
                f"there, e.g. {key}=[{example}]"
            )
        else:
            hint = f"check the scan names ({origin}) and that the data root holds them"
        if present:
            hint += ", or set data.on_bad_sample=skip to leave out the scans without a folder"
        err = DataFormatError(first, problem, hint=hint)
        if not present:
            raise err
        self._scan_problem(err, missing)
        return present

    def _build(self, scans: list[str], depth_policy: DepthPolicy) -> list[Sample]:
        candidates: list[Sample] = []
        for scan in self._present_scans(scans):
            candidates += self._scan_candidates(scan)
        self.has_depth, candidates = self._decide_depth(candidates, depth_policy)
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
        pair_path = layout.pair_file(scan)
        try:
            pairs = read_pair_file(pair_path)
        except DataFormatError as pair_error:
            self._scan_problem(pair_error, [scan])
            return []
        self.pairs[scan] = {ref: [src for src, _ in sources] for ref, sources in pairs.items()}
        lines = pair_line_numbers(pair_path)
        samples = []
        need = self.num_views - 1
        # the suggested view count must work for every reference view of the scan, not just this one
        fewest = min((len(sources) for sources in self.pairs[scan].values()), default=0)
        for ref, sources in self.pairs[scan].items():
            if len(sources) < need:
                too_few = DataFormatError(
                    pair_path,
                    f"scan {scan}: view {ref} has {len(sources)} source views, {need} needed",
                    lines[ref],
                    hint=f"use fewer views per sample ({self._key('views')}={fewest + 1} or less: the fewest "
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
            if cam_path in self.cameras:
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
                self.cameras[cam_path] = read_cam_file(cam_path)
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
                stacklevel=5,
            )
        return not missing, candidates

    def _check_files(self, candidates: list[Sample]) -> list[Sample]:
        full = self.validate == "full"
        image_paths = {self.layout.image_file(s.scan, v, s.light) for s in candidates for v in s.view_ids}
        depth_paths = set()
        if self.has_depth:
            depth_paths = {self.layout.depth_file(s.scan, s.view_ids[0]) for s in candidates}
        image_sizes = self._run_checks(sorted(image_paths), lambda p: check_image_file(p, full))
        depth_sizes = self._run_checks(
            sorted(p for p in depth_paths if p is not None), lambda p: check_depth_file(p, full)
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
                self.image_sizes[path] = size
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
            camera_path = self.layout.camera_file(sample.scan, view)
            problem = principal_point_problem(camera_path, self.cameras[camera_path].intrinsic, size, path)
            if problem is not None:
                return problem
            height, width = size
            try:
                self.transform.output_size(height, width)
            except ValueError as err:
                crop = self._key("crop")
                return DataFormatError(path, str(err), hint=f"make {crop} fit the image (or {crop}=null)")
        ref_path = self.layout.image_file(sample.scan, sample.view_ids[0], sample.light)
        for view, size in zip(sample.view_ids[1:], sizes[1:], strict=True):
            path = self.layout.image_file(sample.scan, view, sample.light)
            problem = source_size_problem(path, view, size, sample.view_ids[0], ref_path, sizes[0])
            if problem is not None:
                return problem
        if self.has_depth:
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
        messages = [
            f"{self.name}: skipping {_scan_count(scans)}: {err}"
            for err, scans in self._scan_problems.values()
        ]
        messages += [
            f"{self.name}: skipping {count} sample(s): {err}" for err, count in self._problem_counts.values()
        ]
        if not messages:
            return
        for message in messages[:MAX_WARNINGS]:
            warnings.warn(message, BadSampleWarning, stacklevel=6)
        if len(messages) > MAX_WARNINGS:
            warnings.warn(
                f"{self.name}: {len(messages) - MAX_WARNINGS} more problems not shown",
                BadSampleWarning,
                stacklevel=6,
            )
        samples = sum(n for _, n in self._problem_counts.values())
        scans = len({scan for _, names in self._scan_problems.values() for scan in names})
        log.warning(
            "%s: skipped %d sample(s) and %d scan(s) for %d problem(s)",
            self.name,
            samples,
            scans,
            len(messages),
        )


def _scan_count(scans: Sequence[str]) -> str:
    """``scan 'scan3'`` or ``3 scans (scan3, scan5, scan9)``."""
    if len(scans) == 1:
        return f"scan {scans[0]!r}"
    shown = ", ".join(scans[:6]) + (", ..." if len(scans) > 6 else "")
    return f"{len(scans)} scans ({shown})"
