"""Test-time export during ``trainer.test``: the Lightning side (gather, buffer per scan, finish a scan).

Per-view results of every process are gathered to rank 0, which alone writes files (names in
:mod:`mscvp_lit.export.layout`); a scan is fused and evaluated (:func:`mscvp_lit.export.fuse_and_evaluate`,
the step ``python -m mscvp_lit.export --run-dir`` runs too) as soon as all views that the test set visits
for it (``reference_views(scan)``) have arrived, and otherwise at the end of the test epoch. Metrics are
logged as ``test/acc``, ``test/comp``, ``test/overall`` (evaluator ``dtu``) or ``test/gt_acc`` ...
(``gt_depth``), plus per scan, and written to ``pointcloud_metrics.json``.

A view whose depth or confidence holds NaN or inf is named in a warning, written with those pixels 0
(invalid), left out of fusion and counted as ``test/nonfinite_views``; the others are fused as usual.
Each view's ``unseen_fraction`` (no source sees that part of it) goes to ``pointcloud_metrics.json``,
with a warning above ``UNSEEN_WARNING``; its mean per scan is logged as ``test/<scan>/unseen_fraction``.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
import torch.distributed as dist
from lightning.pytorch.loggers import WandbLogger

from mscvp_lit.callbacks.batch_hooks import BatchEnd, BatchEndHooks
from mscvp_lit.export import (
    DTUEvaluator,
    ExportDataset,
    PointCloudEvaluator,
    RunLayout,
    ScanFusion,
    ScanViews,
    ViewFiles,
    ViewRecord,
    check_export_dataset,
    fuse_and_evaluate,
    make_evaluator,
    records_from_batch,
    summarize,
    write_metrics_json,
)

# a view whose depth map is more than this fraction unseen by every source gets a warning
UNSEEN_WARNING = 0.5


def _limits_batches(limit: object) -> bool:
    """Whether Lightning's ``limit_test_batches`` value stops a test early: a batch count (int), or a
    fraction below 1."""
    if isinstance(limit, bool):
        return False
    return isinstance(limit, int) or (isinstance(limit, float) and limit < 1.0)


class DepthMapExport(BatchEndHooks):
    """Writes each tested view's files, fuses each scan into ``points/<scan>.ply`` and evaluates the clouds.

    Args:
        output_dir: root of every output (the run's output dir).
        fusion: a fusion preset, a name of :data:`mscvp_lit.fusion.FUSION_PRESETS`.
        fusion_overrides: settings replacing the preset's (fields of its ``FusionThresholds`` or
            ``FusibileSettings``).
        evaluator: the point-cloud evaluation: an evaluator (the app's config builds one with
            :func:`~mscvp_lit.export.make_evaluator`), None for none, or a name of
            :data:`~mscvp_lit.export.EVALUATORS` built with that function's defaults: ``dtu`` (DTU point
            clouds; none without their root), ``gt_depth`` (clouds back-projected from the test set's
            ground-truth depth) or ``none``.
        view_files: which per-view files to write (:class:`~mscvp_lit.export.ViewFiles`; None: all).
        fuse_points: fuse each scan (and evaluate it).
        range_figures_per_scan: number of views per scan (the first ones the test set visits) that get a
            depth-search-range figure; 0 disables, -1 = every view.
        fusion_device: "auto" (the module's device), "cpu" or a torch device string.
        export_gipuma: also write a fusibile workspace per scan.
    """

    def __init__(
        self,
        output_dir: str,
        fusion: str = "cvp",
        fusion_overrides: dict[str, Any] | None = None,
        evaluator: PointCloudEvaluator | str | None = "gt_depth",
        view_files: ViewFiles | None = None,
        fuse_points: bool = True,
        range_figures_per_scan: int = 1,
        fusion_device: str = "auto",
        export_gipuma: bool = False,
    ) -> None:
        super().__init__()
        self.output_dir = Path(output_dir)
        self.layout = RunLayout(self.output_dir)
        self.view_files = view_files if view_files is not None else ViewFiles()
        self.fusion = ScanFusion.from_config(fusion, fusion_overrides)
        self.evaluator = make_evaluator(evaluator) if isinstance(evaluator, str) else evaluator
        self.fuse_points = fuse_points
        self.range_figures_per_scan = range_figures_per_scan
        self.fusion_device = fusion_device
        self.export_gipuma = export_gipuma
        self._dataset: ExportDataset | None = None
        self._reset()

    @property
    def dtu_gt_root(self) -> Path | None:
        """The DTU ground truth the clouds are evaluated against (None unless evaluator ``dtu``)."""
        return self.evaluator.root if isinstance(self.evaluator, DTUEvaluator) else None

    # ----------------------------------------------------------------------------------- state
    def _reset(self) -> None:
        self._buffers: dict[str, dict[int, ViewRecord]] = {}  # only while fusing
        self._seen: dict[str, set[int]] = {}  # views written per scan
        self._expected: dict[str, set[int]] = {}  # views the test set visits per scan
        self._figure_views: set[tuple[str, int]] = set()
        self._finished: set[str] = set()
        self.scan_metrics: dict[str, dict[str, Any]] = {}
        self.nonfinite_views: dict[str, list[int]] = {}  # written as 0, not fused
        self.unseen_fractions: dict[str, dict[int, float]] = {}
        # views the test set has but the test loop did not reach (trainer.limit_test_batches), per scan
        self.untested_views: dict[str, list[int]] = {}
        self.test_batch_limit: int | float | None = None  # the trainer's limit_test_batches
        self.test_batch_size = 0  # the most samples a test batch held (on one process)

    @staticmethod
    def _test_dataset(trainer: L.Trainer) -> Any:
        datamodule = getattr(trainer, "datamodule", None)
        dataset = getattr(datamodule, "test_dataset", None) if datamodule is not None else None
        if dataset is None:
            loaders = getattr(trainer, "test_dataloaders", None)
            if isinstance(loaders, list | tuple) and loaders:
                loaders = loaders[0]
            dataset = getattr(loaders, "dataset", None)
        return dataset

    def _expect(self, scan: str) -> None:
        """Note the views the test set visits for ``scan`` and those that get a range figure."""
        if scan in self._expected:
            return
        assert self._dataset is not None
        views = [int(v) for v in self._dataset.reference_views(scan)]
        self._expected[scan] = set(views)
        count = self.range_figures_per_scan
        self._figure_views.update((scan, v) for v in (views if count < 0 else views[:count]))

    # ----------------------------------------------------------------------------------- hooks
    def check_test_inputs(self, datamodule: Any, dataset: Any = None) -> None:
        """Check the test dataset's interface and the evaluator's reference for every test scan (the app
        calls it before training, too). Raises :class:`~mscvp_lit.errors.ConfigError` or
        :class:`~mscvp_lit.errors.DataFormatError` naming what is missing."""
        if dataset is None:
            dataset = getattr(datamodule, "test_dataset", None)
        self._dataset = check_export_dataset(dataset)
        if self.fuse_points and self.evaluator is not None:
            self.evaluator.check([str(s) for s in self._dataset.scans])

    def on_test_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self._reset()
        self.check_test_inputs(getattr(trainer, "datamodule", None), self._test_dataset(trainer))

    def test_batch_done(self, trainer: L.Trainer, end: BatchEnd) -> None:
        batch = end.batch
        for scan in {str(s) for s in batch["scan"]}:
            self._expect(scan)
        self.test_batch_size = max(self.test_batch_size, len(batch["scan"]))
        records = self._gather(
            trainer, records_from_batch(end.outputs, batch, keep_levels=self._figure_views)
        )
        if not trainer.is_global_zero:
            return
        uses_depth_gt = self.evaluator is not None and self.evaluator.uses_depth_gt
        for record in records:
            self._expect(record.scan)
            seen = self._seen.setdefault(record.scan, set())
            if record.view in seen or record.scan in self._finished:
                continue  # duplicated by a distributed sampler's padding
            self._check_view(record)
            figure = self.view_files.write(self.layout, record)
            if figure is not None:
                self._log_figure(trainer, record, figure)
            seen.add(record.view)
            if self.fuse_points and not record.nonfinite_pixels:
                record.levels = None
                if not uses_depth_gt:
                    record.depth_gt = None
                self._buffers.setdefault(record.scan, {})[record.view] = record
        for scan in sorted({r.scan for r in records}):
            if scan not in self._finished and self._expected[scan] <= self._seen[scan]:
                self._finish_scan(trainer.lightning_module, scan)

    def on_test_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        summary: dict[str, float] = {}
        self.test_batch_limit = getattr(trainer, "limit_test_batches", None)
        if trainer.is_global_zero:
            for scan in sorted(set(self._seen) - self._finished):
                missing = sorted(self._expected[scan] - self._seen[scan])
                if missing:
                    self.untested_views[scan] = missing
                    cut = f"; trainer.limit_test_batches={self.test_batch_limit} ended the test"
                    warnings.warn(
                        f"{scan}: fusing without views {missing} (not in the test output"
                        f"{cut if _limits_batches(self.test_batch_limit) else ''})",
                        stacklevel=2,
                    )
                self._finish_scan(pl_module, scan)
            summary = summarize(self.scan_metrics)
            if self.fuse_points:
                views = {
                    scan: {
                        "nonfinite_views": self.nonfinite_views.get(scan, []),
                        "unseen_fraction": {
                            str(v): u for v, u in sorted(self.unseen_fractions.get(scan, {}).items())
                        },
                    }
                    for scan in sorted(self._seen)
                }
                write_metrics_json(
                    self.layout.metrics, self.fusion, self.dtu_gt_root, self.scan_metrics, summary, views
                )
            summary["test/nonfinite_views"] = float(sum(len(v) for v in self.nonfinite_views.values()))
            for scan, fractions in sorted(self.unseen_fractions.items()):
                summary[f"test/{scan}/unseen_fraction"] = float(np.mean(list(fractions.values())))
        if trainer.world_size > 1:
            summary = trainer.strategy.broadcast(summary, src=0)
        for key, value in summary.items():
            pl_module.log(key, float(value), sync_dist=False)

    # ----------------------------------------------------------------------------------- helpers
    @staticmethod
    def _gather(trainer: L.Trainer, records: list[ViewRecord]) -> list[ViewRecord]:
        """All processes' records on rank 0 (others get an empty list); a no-op on one process."""
        if trainer.world_size <= 1 or not (dist.is_available() and dist.is_initialized()):
            return records
        gathered: list[list[ViewRecord] | None] = [None] * trainer.world_size
        dist.all_gather_object(gathered, records)
        if not trainer.is_global_zero:
            return []
        return [r for part in gathered for r in (part or [])]

    @staticmethod
    def _log_figure(trainer: L.Trainer, record: ViewRecord, figure: np.ndarray) -> None:
        for logger in trainer.loggers:
            if isinstance(logger, WandbLogger):
                caption = f"{record.scan} view {record.view:08d}"
                logger.log_image(key="test/depth_range", images=[figure], caption=[caption])

    def _check_view(self, record: ViewRecord) -> None:
        """Warn about a view with non-finite depth (written as 0, not fused) or that no source sees."""
        name = f"{record.scan} view {record.view:08d}"
        if record.nonfinite_pixels:
            where = f" to {self.layout.depth(record.scan, record.view)}" if self.view_files.maps else ""
            self.nonfinite_views.setdefault(record.scan, []).append(record.view)
            warnings.warn(
                f"{name}: {record.nonfinite_pixels} of {record.depth.size} depth pixels "
                f"({100 * record.nonfinite_pixels / record.depth.size:.1f} %) were NaN or inf; written as 0 "
                f"(invalid){where} and left out of fusion",
                stacklevel=2,
            )
        if record.unseen_fraction is None:
            return
        self.unseen_fractions.setdefault(record.scan, {})[record.view] = record.unseen_fraction
        if record.unseen_fraction > UNSEEN_WARNING:
            warnings.warn(
                f"{name}: no source view sees {100 * record.unseen_fraction:.1f} % of the depth map (depth "
                "there is the coarser estimate, confidence 0): its pair-list sources barely overlap it",
                stacklevel=2,
            )

    def _device(self, pl_module: L.LightningModule) -> torch.device:
        if self.fusion_device == "auto":
            return pl_module.device
        return torch.device(self.fusion_device)

    def _finish_scan(self, pl_module: L.LightningModule, scan: str) -> None:
        """Write the scan's pair list, fuse, write and evaluate it, then free its buffer."""
        assert self._dataset is not None
        records = list(self._buffers.pop(scan, {}).values())
        self._finished.add(scan)
        pairs = {int(v): [int(s) for s in sources] for v, sources in self._dataset.pairs(scan).items()}
        self.view_files.write_pair_list(self.layout, scan, pairs)
        if not self.fuse_points:
            return
        if not records:
            bad = sorted(self.nonfinite_views.get(scan, []))
            if bad:
                warnings.warn(
                    f"{scan}: no usable view to fuse (every tested view {bad} had NaN or inf depth); "
                    f"no point cloud written",
                    stacklevel=2,
                )
                self.scan_metrics[scan] = {"num_views": 0, "num_points": 0}
            return
        views = ScanViews.from_records(scan, records, pairs)
        ply = self.layout.points(scan)
        self.scan_metrics[scan] = fuse_and_evaluate(
            views, self.fusion, self.evaluator, ply, self._device(pl_module)
        )
        if self.export_gipuma:
            self.fusion.write_gipuma_workspace(views, self.layout.gipuma(scan))
