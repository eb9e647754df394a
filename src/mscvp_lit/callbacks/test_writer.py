"""Test-time writer: per-view depth / confidence export, previews, range figures, per-scan fusion and
point-cloud metrics.

Output layout under ``output_dir``::

    depth/<scan>/{view:08d}.pfm            confidence/<scan>/{view:08d}.pfm
    cams/<scan>/{view:08d}_cam.txt         K (at the depth maps' size) and extrinsic; cams/<scan>/pair.txt
    images/<scan>/{view:08d}.jpg           reference image at the depth maps' size (colours for re-fusion)
    previews/<scan>/{view:08d}_depth.png   _confidence.png   _error.png (where GT depth exists)
    figures/<scan>_{view:08d}_range.png    per-level depth search range (paper Fig. 3b)
    points/<scan>.ply                      fused coloured point cloud
    gipuma/<scan>/                         fusibile workspace (optional)
    pointcloud_metrics.json                per-scan and mean metrics

Per-view results of every process are gathered to rank 0, which alone writes files; a scan is fused as
soon as all views that the test set visits for it (``test_dataset.reference_views(scan)``) have arrived,
and otherwise at the end of the test epoch. Metrics are logged as ``test/acc``, ``test/comp``,
``test/overall`` (DTU ground truth) or ``test/gt_acc`` ... (clouds from GT depth), plus per scan.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
import torch.distributed as dist
from lightning.pytorch.loggers import WandbLogger

from mscvp_lit.callbacks.records import ViewRecord, records_from_batch
from mscvp_lit.callbacks.scan_fusion import fuse_records, gt_depth_metrics
from mscvp_lit.data.io import (
    CameraFile,
    DataFormatError,
    write_bytes_atomic,
    write_cam_file,
    write_image,
    write_pair_file,
    write_pfm,
)
from mscvp_lit.evaluation.dtu import evaluate_scan
from mscvp_lit.evaluation.dtu_io import missing_gt_files, scan_number
from mscvp_lit.fusion import fusion_preset, write_gipuma_workspace
from mscvp_lit.fusion.ply import write_ply
from mscvp_lit.visualization import (
    colorize_confidence,
    colorize_depth,
    colorize_error,
    depth_range_figure,
    write_png,
)

_METRIC_KEYS = ("acc", "comp", "overall")
_CAM_DEPTH_PLANES = 256  # depth line of the written camera files: min, (max - min) / 256, 256, max


class TestTimeWriter(L.Callback):
    """Writes depth/confidence maps, previews and fused point clouds during ``trainer.test`` and evaluates
    the clouds.

    Args:
        output_dir: root of every output (the run's output dir).
        dtu_gt_root: DTU evaluation ground truth (``Points/``, ``ObsMask/``) or None.
        fusion: fusion preset name (``cvp``, ``mvsnet``, ``dynamic``, ``fusibile``).
        fusion_overrides: settings replacing the preset's (fields of its ``FusionThresholds`` or
            ``FusibileSettings``).
        write_maps: write the PFM depth / confidence maps.
        write_cameras: write each view's camera file and the scan's pair list (scores 0), and
            ``write_images`` the reference images, so that ``python -m mscvp_lit.fusion --run-dir`` can fuse
            the run again with other thresholds.
        write_previews: write colourised PNG previews.
        fuse_points: fuse each scan into ``points/<scan>.ply`` (and evaluate it).
        range_figures_per_scan: number of views per scan (the first ones the test set visits) that get a
            depth-search-range figure; 0 disables, -1 = every view.
        range_row_fraction: the image row of the figure, as a fraction of the height.
        error_vmax: colour-scale maximum of the error preview (scene units); None = 2 % of the depth range.
        dtu_thin, dtu_max_dist: DTU evaluation thinning distance and outlier distance (mm).
        gt_max_points: GT-depth reference cloud size limit; gt_max_dist: distance cap of that comparison
            (None = no cap).
        seed: seed of thinning / sub-sampling.
        fusion_device: "auto" (the module's device), "cpu" or a torch device string.
        export_gipuma: also write a fusibile workspace per scan.
    """

    __test__ = False  # not a pytest test class despite its name

    def __init__(
        self,
        output_dir: str,
        dtu_gt_root: str | None = None,
        fusion: str = "cvp",
        fusion_overrides: dict[str, Any] | None = None,
        write_maps: bool = True,
        write_cameras: bool = True,
        write_images: bool = True,
        write_previews: bool = True,
        fuse_points: bool = True,
        range_figures_per_scan: int = 1,
        range_row_fraction: float = 0.5,
        error_vmax: float | None = None,
        dtu_thin: float = 0.2,
        dtu_max_dist: float = 20.0,
        gt_max_points: int = 2_000_000,
        gt_max_dist: float | None = None,
        seed: int = 0,
        fusion_device: str = "auto",
        export_gipuma: bool = False,
    ) -> None:
        super().__init__()
        self.output_dir = Path(output_dir)
        self.dtu_gt_root = Path(dtu_gt_root) if dtu_gt_root else None
        preset = fusion_preset(fusion)
        base = preset.as_kwargs()
        unknown = set(fusion_overrides or {}) - set(base)
        if unknown:
            raise ValueError(
                f"TestTimeWriter: unknown fusion_overrides {sorted(unknown)}; allowed {sorted(base)}"
            )
        merged = {**base, **dict(fusion_overrides or {})}
        # lists (also OmegaConf ListConfig) become tuples of plain numbers
        merged = {
            k: tuple(v) if isinstance(v, Sequence) and not isinstance(v, str) else v
            for k, v in merged.items()
        }
        self.thresholds = preset.with_overrides(**merged)
        self.fusion_name = fusion
        self.write_maps = write_maps
        self.write_cameras = write_cameras
        self.write_images = write_images
        self.write_previews = write_previews
        self.fuse_points = fuse_points
        self.range_figures_per_scan = range_figures_per_scan
        self.range_row_fraction = range_row_fraction
        self.error_vmax = error_vmax
        self.dtu_thin = dtu_thin
        self.dtu_max_dist = dtu_max_dist
        self.gt_max_points = gt_max_points
        self.gt_max_dist = gt_max_dist
        self.seed = seed
        self.fusion_device = fusion_device
        self.export_gipuma = export_gipuma
        self._reset()

    # ----------------------------------------------------------------------------------- state
    def _reset(self) -> None:
        self._buffers: dict[str, dict[int, ViewRecord]] = {}  # only while fusing
        self._seen: dict[str, set[int]] = {}  # views written per scan
        self._expected: dict[str, set[int] | None] = {}
        self._figure_views: dict[str, set[int]] = {}
        self._finished: set[str] = set()
        self.scan_metrics: dict[str, dict[str, Any]] = {}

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

    def _scan_views(self, trainer: L.Trainer, scan: str) -> set[int] | None:
        """View ids the test set visits for ``scan`` (None when the dataset does not say)."""
        if scan not in self._expected:
            dataset = self._test_dataset(trainer)
            views = None
            if dataset is not None and hasattr(dataset, "reference_views"):
                views = [int(v) for v in dataset.reference_views(scan)]
            self._expected[scan] = set(views) if views is not None else None
            count = self.range_figures_per_scan
            chosen = views if count < 0 else (views[:count] if views is not None else [])
            self._figure_views[scan] = set(chosen or [])
        return self._expected[scan]

    def _pairs(self, trainer: L.Trainer, scan: str) -> dict[int, list[int]] | None:
        dataset = self._test_dataset(trainer)
        if dataset is None or not hasattr(dataset, "pairs"):
            return None
        return {int(k): [int(s) for s in v] for k, v in dataset.pairs(scan).items()}

    def _uses_dtu_gt(self, scan: str) -> bool:
        if self.dtu_gt_root is None:
            return False
        try:
            scan_number(scan)
        except ValueError:
            return False
        return True

    # ----------------------------------------------------------------------------------- hooks
    def on_test_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self._reset()
        datamodule = getattr(trainer, "datamodule", None)
        self.check_test_inputs(datamodule, self._test_dataset(trainer))

    def check_test_inputs(self, datamodule: Any, dataset: Any = None) -> None:
        """Check the DTU ground truth of every test scan (the app calls it before training, too).

        Raises :class:`DataFormatError` naming the missing folder or file.
        """
        if self.dtu_gt_root is None:
            # a DataModule that knows its ground truth (e.g. the generated synthetic scenes) provides it
            provided = getattr(datamodule, "dtu_gt_root", None)
            self.dtu_gt_root = Path(provided) if provided else None
        if self.dtu_gt_root is None or not self.fuse_points:
            return
        hint = (
            "point data.dtu_gt_root at the DTU evaluation data (Points/stl, ObsMask), or set "
            "data.dtu_gt_root=null to test without point-cloud metrics"
        )
        if not self.dtu_gt_root.is_dir():
            raise DataFormatError(self.dtu_gt_root, "the DTU ground-truth folder does not exist", hint=hint)
        if dataset is None:
            dataset = getattr(datamodule, "test_dataset", None)
        for scan in getattr(dataset, "scans", None) or []:
            if self._uses_dtu_gt(scan):
                missing = missing_gt_files(self.dtu_gt_root, scan)
                if missing:
                    raise DataFormatError(
                        missing[0],
                        f"DTU ground truth of {scan} is incomplete: missing "
                        + ", ".join(str(p) for p in missing),
                        hint=hint,
                    )

    def on_test_batch_end(
        self,
        trainer: L.Trainer,
        pl_module: L.LightningModule,
        outputs: Any,
        batch: Any,
        batch_idx: int,
        dataloader_idx: int = 0,
    ) -> None:
        scans = {str(s) for s in batch["scan"]}
        for scan in scans:
            self._scan_views(trainer, scan)
        keep = {(s, int(v)) for s, views in self._figure_views.items() for v in views}
        if self.range_figures_per_scan != 0:
            # scans without a view list: a figure for the first views that arrive
            for scan in scans:
                if self._expected.get(scan) is None:
                    already = len(self._seen.get(scan, set()))
                    ids = [
                        int(v)
                        for v, s in zip(batch["view_ids"][:, 0].tolist(), batch["scan"])
                        if str(s) == scan
                    ]
                    limit = (
                        len(ids) if self.range_figures_per_scan < 0 else self.range_figures_per_scan - already
                    )
                    keep.update((scan, v) for v in ids[: max(limit, 0)])
        records = records_from_batch(outputs, batch, keep_levels=keep)
        records = self._gather(trainer, records)
        if not trainer.is_global_zero:
            return
        for record in records:
            seen = self._seen.setdefault(record.scan, set())
            if record.view in seen or record.scan in self._finished:
                continue  # duplicated by a distributed sampler's padding
            self._write_view(trainer, record)
            seen.add(record.view)
            if self.fuse_points:
                record.levels = None
                if self._uses_dtu_gt(record.scan):
                    record.depth_gt = None  # the reference cloud comes from the DTU ground truth
                self._buffers.setdefault(record.scan, {})[record.view] = record
        for scan in sorted({r.scan for r in records}):
            expected = self._expected.get(scan)
            if expected is not None and scan not in self._finished and expected <= self._seen[scan]:
                self._finish_scan(trainer, pl_module, scan)

    def on_test_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        summary: dict[str, float] = {}
        if trainer.is_global_zero:
            for scan in sorted(set(self._seen) - self._finished):
                expected = self._expected.get(scan)
                if expected is not None:
                    missing = sorted(expected - self._seen[scan])
                    if missing:
                        warnings.warn(
                            f"{scan}: fusing without views {missing} (not in the test output)", stacklevel=2
                        )
                self._finish_scan(trainer, pl_module, scan)
            summary = self._summary()
            if self.fuse_points:
                self._write_metrics_json(summary)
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

    def _write_view(self, trainer: L.Trainer, record: ViewRecord) -> None:
        name = f"{record.view:08d}"
        if self.write_maps:
            write_pfm(self.output_dir / "depth" / record.scan / f"{name}.pfm", record.depth)
            write_pfm(self.output_dir / "confidence" / record.scan / f"{name}.pfm", record.confidence)
        if self.write_cameras:
            depth_range = record.depth_max - record.depth_min
            camera = CameraFile(
                extrinsic=record.extrinsic,
                intrinsic=record.intrinsic,
                depth_min=record.depth_min,
                depth_interval=depth_range / _CAM_DEPTH_PLANES,
                depth_num=_CAM_DEPTH_PLANES,
                depth_max=record.depth_max,
            )
            write_cam_file(self.output_dir / "cams" / record.scan / f"{name}_cam.txt", camera)
        if self.write_images:
            write_image(self.output_dir / "images" / record.scan / f"{name}.jpg", record.image)
        if self.write_previews:
            folder = self.output_dir / "previews" / record.scan
            write_png(
                folder / f"{name}_depth.png", colorize_depth(record.depth, record.depth_min, record.depth_max)
            )
            write_png(folder / f"{name}_confidence.png", colorize_confidence(record.confidence))
            if record.depth_gt is not None and (record.depth_gt > 0).any():
                vmax = self.error_vmax or 0.02 * (record.depth_max - record.depth_min)
                error = colorize_error(record.depth, record.depth_gt, record.depth_gt > 0, vmax)
                write_png(folder / f"{name}_error.png", error)
        if record.levels:
            figure = depth_range_figure(
                record.levels,
                record.depth_gt,
                row_fraction=self.range_row_fraction,
                title=f"{record.scan} view {record.view}",
            )
            write_png(self.output_dir / "figures" / f"{record.scan}_{name}_range.png", figure)
            for logger in trainer.loggers:
                if isinstance(logger, WandbLogger):
                    logger.log_image(
                        key="test/depth_range", images=[figure], caption=[f"{record.scan} view {name}"]
                    )

    def _device(self, pl_module: L.LightningModule) -> torch.device:
        if self.fusion_device == "auto":
            return pl_module.device
        return torch.device(self.fusion_device)

    def _finish_scan(self, trainer: L.Trainer, pl_module: L.LightningModule, scan: str) -> None:
        """Fuse, write and evaluate one scan, then free its buffer."""
        records = list(self._buffers.get(scan, {}).values())
        self._finished.add(scan)
        pairs = self._pairs(trainer, scan)
        if self.write_cameras and pairs is not None:
            table = {view: [(s, 0.0) for s in sources] for view, sources in pairs.items()}
            write_pair_file(self.output_dir / "cams" / scan / "pair.txt", table)
        if not self.fuse_points or not records:
            self._buffers.pop(scan, None)
            return
        points, colors = fuse_records(
            scan, records, pairs, self.fusion_name, self.thresholds.as_kwargs(), self._device(pl_module)
        )
        write_ply(self.output_dir / "points" / f"{scan}.ply", points, colors)
        metrics: dict[str, Any] = {"num_views": len(records), "num_points": len(points)}
        if self._uses_dtu_gt(scan):
            assert self.dtu_gt_root is not None
            dtu = evaluate_scan(
                points,
                str(self.dtu_gt_root),
                scan,
                thin=self.dtu_thin,
                max_dist=self.dtu_max_dist,
                seed=self.seed,
            )
            metrics.update(dtu)
        else:
            gt = gt_depth_metrics(
                points, records, max_points=self.gt_max_points, max_dist=self.gt_max_dist, seed=self.seed
            )
            if gt is not None:
                metrics.update({f"gt_{k}": v for k, v in gt.items()})
        if self.export_gipuma:
            ordered = sorted(records, key=lambda r: r.view)
            write_gipuma_workspace(
                self.output_dir / "gipuma" / scan,
                [f"{r.view:08d}.png" for r in ordered],
                np.stack([r.depth for r in ordered]),
                np.stack([r.confidence for r in ordered]),
                np.stack([r.intrinsic for r in ordered]),
                np.stack([r.extrinsic for r in ordered]),
                np.stack([r.image for r in ordered]),
                conf_threshold=self.thresholds.conf_threshold,
            )
        self.scan_metrics[scan] = metrics
        self._buffers.pop(scan, None)

    def _summary(self) -> dict[str, float]:
        """Loggable metrics: per scan and the mean over scans, for DTU and GT-depth metrics."""
        summary: dict[str, float] = {}
        for prefix in ("", "gt_"):
            for key in _METRIC_KEYS:
                name = f"{prefix}{key}"
                values = []
                for scan, metrics in sorted(self.scan_metrics.items()):
                    if name in metrics:
                        summary[f"test/{scan}/{name}"] = float(metrics[name])
                        values.append(float(metrics[name]))
                finite = [v for v in values if math.isfinite(v)]
                if values:
                    summary[f"test/{name}"] = (
                        float(np.mean(finite)) if len(finite) == len(values) else float("nan")
                    )
        return summary

    def _write_metrics_json(self, summary: dict[str, float]) -> None:
        content = {
            "fusion": {"preset": self.fusion_name, **self.thresholds.as_kwargs()},
            "dtu_gt_root": str(self.dtu_gt_root) if self.dtu_gt_root else None,
            "scans": self.scan_metrics,
            "mean": {k.removeprefix("test/"): v for k, v in summary.items() if k.count("/") == 1},
        }
        text = json.dumps(_finite_or_none(content), indent=2, default=_json_default, allow_nan=False)
        write_bytes_atomic(self.output_dir / "pointcloud_metrics.json", (text + "\n").encode())


def _finite_or_none(value: Any) -> Any:
    """NaN / inf floats become None (JSON null), recursively."""
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite_or_none(v) for v in value]
    if isinstance(value, float | np.floating) and not math.isfinite(float(value)):
        return None
    return value


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple):
        return list(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
