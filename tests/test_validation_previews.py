"""Validation previews reach wandb and TensorBoard after each validation pass (issue: outputs people can
look at while a run trains)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch
import wandb
from lightning.pytorch.loggers import CSVLogger, TensorBoardLogger, WandbLogger
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from mscvp_lit.callbacks.validation_previews import ValidationPreviews, view_previews


def _batch_and_outputs(batch_size: int = 2, height: int = 16, width: int = 24) -> tuple[dict, dict]:
    gen = torch.Generator().manual_seed(0)
    depth_gt = 500.0 + 100.0 * torch.rand(batch_size, height, width, generator=gen)
    batch = {
        "depth": depth_gt,
        "mask": depth_gt > 520.0,
        "depth_min": torch.full((batch_size,), 400.0, dtype=torch.float64),
        "depth_max": torch.full((batch_size,), 800.0, dtype=torch.float64),
        "scan": [f"scan{i}" for i in range(batch_size)],
        "view_ids": torch.arange(batch_size * 3).view(batch_size, 3),
    }
    coarse = depth_gt[:, ::2, ::2]
    outputs = {
        "depth": depth_gt + 5.0,
        "confidence": torch.rand(batch_size, height, width, generator=gen),
        "levels": [
            {"depth": coarse, "hyp_min": coarse - 50.0, "hyp_max": coarse + 50.0},
            {"depth": depth_gt + 5.0, "hyp_min": depth_gt - 10.0, "hyp_max": depth_gt + 10.0},
        ],
    }
    return batch, outputs


def _trainer(loggers: list, step: int, sanity: bool = False) -> SimpleNamespace:
    return SimpleNamespace(loggers=loggers, global_step=step, sanity_checking=sanity, is_global_zero=True)


def _one_pass(callback: ValidationPreviews, trainer: SimpleNamespace, batches: int = 2) -> None:
    callback.on_validation_epoch_start(trainer, None)  # type: ignore[arg-type]
    for index in range(batches):
        batch, outputs = _batch_and_outputs()
        callback.on_validation_batch_end(trainer, None, outputs, batch, index)  # type: ignore[arg-type]
    callback.on_validation_epoch_end(trainer, None)  # type: ignore[arg-type]


def test_previews_are_wide_and_show_depth_error_and_confidence() -> None:
    batch, outputs = _batch_and_outputs()
    with_gt = view_previews(
        outputs["depth"][0].numpy(),
        outputs["confidence"][0].numpy(),
        400.0,
        800.0,
        batch["depth"][0].numpy(),
        batch["mask"][0].numpy(),
    )
    without_gt = view_previews(outputs["depth"][0].numpy(), outputs["confidence"][0].numpy(), 400.0, 800.0)
    assert with_gt.dtype == np.uint8 and with_gt.shape[2] == 3
    # three panels of at least 320 px (24 px maps enlarged 14x = 336) against two without ground truth
    assert with_gt.shape[1] >= 3 * 320 and 2 * 320 <= without_gt.shape[1] < 3 * 320


def test_each_validation_pass_logs_previews_to_tensorboard(tmp_path: Path) -> None:
    logger = TensorBoardLogger(tmp_path, name="tb", version="")
    callback = ValidationPreviews(num_views=3)
    _one_pass(callback, _trainer([logger], step=0, sanity=True))  # the sanity check logs nothing
    _one_pass(callback, _trainer([logger], step=10))
    _one_pass(callback, _trainer([logger], step=20))
    logger.experiment.flush()
    events = EventAccumulator(str(tmp_path / "tb"), size_guidance={"images": 0})
    events.Reload()
    tags = events.Tags()["images"]
    previews = sorted(t for t in tags if t.startswith("val/previews/"))
    ranges = sorted(t for t in tags if t.startswith("val/depth_range/"))
    # 3 views of the 2 x 2 samples, the third from the second batch
    assert previews == [
        "val/previews/0_scan0_view_00000000",
        "val/previews/1_scan1_view_00000003",
        "val/previews/2_scan0_view_00000000",
    ]
    assert len(ranges) == 3
    assert [event.step for event in events.Images(previews[0])] == [10, 20]
    assert events.Images(previews[0])[0].width >= 3 * 320


def test_previews_reach_an_offline_wandb_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("WANDB_MODE", "offline")
    monkeypatch.setenv("WANDB_SILENT", "true")
    wandb.finish()  # a run an earlier test left open would be reused, with its own folder
    logger = WandbLogger(save_dir=str(tmp_path), offline=True, project="previews")
    csv = CSVLogger(tmp_path)  # loggers without images are left alone
    _one_pass(ValidationPreviews(num_views=2), _trainer([logger, csv], step=5))
    run_dir = Path(logger.experiment.dir)
    logger.experiment.finish()
    pngs = sorted(p.name for p in (run_dir / "media" / "images" / "val").rglob("*.png"))
    assert len([p for p in pngs if p.startswith("previews")]) == 2
    assert len([p for p in pngs if p.startswith("depth_range")]) == 2


def test_every_n_passes_and_zero_views(tmp_path: Path) -> None:
    logger = TensorBoardLogger(tmp_path, name="tb", version="")
    callback = ValidationPreviews(num_views=1, every_n_passes=2)
    for step in (1, 2, 3):
        _one_pass(callback, _trainer([logger], step=step))
    logger.experiment.flush()
    events = EventAccumulator(str(tmp_path / "tb"), size_guidance={"images": 0})
    events.Reload()
    assert [e.step for e in events.Images("val/previews/0_scan0_view_00000000")] == [1, 3]
    with pytest.raises(ValueError, match=r"num_views must be >= 0, got -1"):
        ValidationPreviews(num_views=-1)
    with pytest.raises(ValueError, match=r"every_n_passes must be >= 1, got 0"):
        ValidationPreviews(every_n_passes=0)
