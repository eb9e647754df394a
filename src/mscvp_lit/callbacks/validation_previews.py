"""Depth, error and confidence previews and the depth-range figure of a few validation views, logged to
wandb and TensorBoard after every validation pass, so that a run can be looked at while it trains."""

from __future__ import annotations

from typing import Any

import cv2
import lightning as L
import numpy as np
from lightning.pytorch.loggers import TensorBoardLogger, WandbLogger
from torch import Tensor

from mscvp_lit.callbacks.batch_hooks import BatchEnd, BatchEndHooks
from mscvp_lit.export.visualization import (
    colorize_confidence,
    colorize_depth,
    depth_range_figure,
    error_panel,
    preview_panel,
)


def _numpy(value: Tensor) -> np.ndarray:
    return value.detach().float().cpu().numpy()


def _pad_bottom(panel: np.ndarray, height: int) -> np.ndarray:
    """``panel`` [h, w, 3] with white rows below it up to ``height``."""
    pad = np.full((height - panel.shape[0], panel.shape[1], 3), 255, np.uint8)
    return np.concatenate([panel, pad], axis=0)


def view_previews(
    depth: np.ndarray,
    confidence: np.ndarray,
    depth_min: float,
    depth_max: float,
    depth_gt: np.ndarray | None = None,
    mask: np.ndarray | None = None,
    error_vmax: float | None = None,
) -> np.ndarray:
    """One image of a view's previews side by side: depth | |error| (with ground truth) | confidence, each
    at least 320 px wide over its colour bar. depth, confidence, depth_gt, mask: [h, w]. Returns RGB uint8."""
    panels = [
        preview_panel(
            colorize_depth(depth, depth_min, depth_max), depth_min, depth_max, cv2.COLORMAP_TURBO, "depth"
        )
    ]
    if depth_gt is not None:
        valid = (depth_gt > 0) if mask is None else (mask & (depth_gt > 0))
        panels.append(error_panel(depth, depth_gt, valid, error_vmax))
    panels.append(
        preview_panel(colorize_confidence(confidence), 0.0, 1.0, cv2.COLORMAP_INFERNO, "confidence")
    )
    height = max(panel.shape[0] for panel in panels)  # the error panel's bar has a key row
    panels = [_pad_bottom(panel, height) for panel in panels]
    gap = np.full((height, 4, 3), 255, np.uint8)
    joined = [part for panel in panels for part in (panel, gap)][:-1]
    return np.concatenate(joined, axis=1)


class ValidationPreviews(BatchEndHooks):
    """After every ``every_n_passes``-th validation pass, logs the first ``num_views`` validation views:
    ``val/previews`` (depth | error | confidence) and ``val/depth_range`` (the per-level search range
    along the middle row), to every wandb and TensorBoard logger of the trainer (other loggers get
    nothing). Needs ``validation_step`` to return the detached output (``MVSModule`` does).

    Args:
        num_views: views logged per pass (the first ones of the validation set; 0 disables).
        every_n_passes: log every n-th validation pass (the sanity check is never logged).
        error_vmax: colour-scale maximum of the error preview, in depth units (None: the 95th percentile
            of the view's errors, :func:`~mscvp_lit.export.visualization.error_scale`).
    """

    def __init__(self, num_views: int = 4, every_n_passes: int = 1, error_vmax: float | None = None) -> None:
        if num_views < 0:
            raise ValueError(f"callbacks.validation_previews.num_views must be >= 0, got {num_views}")
        if every_n_passes < 1:
            raise ValueError(
                f"callbacks.validation_previews.every_n_passes must be >= 1, got {every_n_passes}"
            )
        self.num_views = num_views
        self.every_n_passes = every_n_passes
        self.error_vmax = error_vmax
        self.passes = 0
        self.previews: list[tuple[str, np.ndarray, np.ndarray | None]] = []

    def _active(self, trainer: L.Trainer) -> bool:
        return (
            self.num_views > 0
            and not trainer.sanity_checking
            and trainer.is_global_zero
            and self.passes % self.every_n_passes == 0
        )

    def on_validation_epoch_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self.previews = []

    def validation_batch_done(self, trainer: L.Trainer, end: BatchEnd) -> None:
        outputs = end.outputs
        if not self._active(trainer) or not isinstance(outputs, dict) or "depth" not in outputs:
            return
        for index in range(outputs["depth"].shape[0]):
            if len(self.previews) >= self.num_views:
                return
            self.previews.append(self._view(outputs, end.batch, index))

    def _view(
        self, outputs: dict[str, Any], batch: dict[str, Any], index: int
    ) -> tuple[str, np.ndarray, np.ndarray | None]:
        """(caption, previews, range figure or None) of sample ``index``."""
        low, high = float(batch["depth_min"][index]), float(batch["depth_max"][index])
        depth_gt = _numpy(batch["depth"][index]) if "depth" in batch else None
        mask = _numpy(batch["mask"][index]).astype(bool) if "mask" in batch else None
        previews = view_previews(
            _numpy(outputs["depth"][index]),
            _numpy(outputs["confidence"][index]),
            low,
            high,
            depth_gt,
            mask,
            self.error_vmax,
        )
        levels = [{k: _numpy(v[index]) for k, v in level.items()} for level in outputs.get("levels", [])]
        caption = f"{batch['scan'][index]} view {int(batch['view_ids'][index, 0]):08d}"
        figure = depth_range_figure(levels, depth_gt, mask, title=caption) if levels else None
        return caption, previews, figure

    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.sanity_checking:
            return
        active, self.passes = self._active(trainer), self.passes + 1
        if not active or not self.previews:
            return
        captions = [caption for caption, _, _ in self.previews]
        images = {"val/previews": [previews for _, previews, _ in self.previews]}
        if all(figure is not None for _, _, figure in self.previews):
            images["val/depth_range"] = [figure for _, _, figure in self.previews]  # type: ignore[misc]
        step = int(trainer.global_step)
        for logger in trainer.loggers:
            for key, values in images.items():
                if isinstance(logger, WandbLogger):
                    logger.log_image(key=key, images=values, caption=captions, step=step)
                elif isinstance(logger, TensorBoardLogger):
                    for number, (caption, image) in enumerate(zip(captions, values)):
                        tag = f"{key}/{number}_{caption.replace(' ', '_')}"
                        logger.experiment.add_image(tag, image, step, dataformats="HWC")
        self.previews = []
