"""The LightningModule around :class:`~mscvp_lit.models.network.PyramidMVSNet`.

It owns no network logic: the network, the loss, the optimiser and the scheduler are injected
(Hydra ``_target_`` / ``_partial_``). It logs every loss term, depth metrics per split and level,
guards against non-finite losses, and returns per-view depth and confidence from ``test_step`` for the
test-time callback. Every stage's normalised entropy and band width are logged in training and
validation (``<split>/stage<i>/entropy``, ``/band``, ``/band_rel``), with a warning when a stage's mean
validation entropy is below ``COLLAPSE_ENTROPY`` (a collapsed softmax).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Mapping
from typing import Any

import lightning as L
import torch
from torch import Tensor, nn

from mscvp_lit.diagnose.stages import (
    COLLAPSE_ENTROPY,
    StageAccumulator,
    StageStatistics,
    collapsed_stages,
    stage_statistics,
)
from mscvp_lit.errors import NonFiniteLossError
from mscvp_lit.evaluation.depth_metrics import PyramidDepthMetrics
from mscvp_lit.models.batch_forward import concatenate_outputs, forward_batch, split_batch
from mscvp_lit.models.components.unet import BATCHNORM_MODES
from mscvp_lit.types import MVSBatch, NetworkOutput, TestStepOutput


def describe_batch(batch: MVSBatch) -> str:
    """``scan24/view3, scan24/view7`` for error messages."""
    view_ids = batch["view_ids"][:, 0].tolist()
    return ", ".join(f"{scan}/view{int(v)}" for scan, v in zip(batch["scan"], view_ids))


def _check_level_weights(net: nn.Module, loss: nn.Module) -> None:
    """A loss with per-level weights must have one per trained level: the loss's own rule
    (``weights_for``, :func:`~mscvp_lit.losses.levels.resolve_level_weights`), checked at start-up."""
    weights_for = getattr(loss, "weights_for", None)
    levels = getattr(net, "num_levels", None)
    if weights_for is not None and levels is not None:
        weights_for(levels)


def step_result(output: NetworkOutput) -> TestStepOutput:
    """The detached depth [B,H,W], confidence [B,H,W] and each level's depth and search range [B,h,w]."""
    return {
        "depth": output["depth"].detach(),
        "confidence": output["confidence"].detach(),
        "levels": [
            {
                "depth": lv["depth"].detach(),
                "hyp_min": lv["hypotheses"].detach().amin(1),
                "hyp_max": lv["hypotheses"].detach().amax(1),
            }
            for lv in output["levels"]
        ],
    }


class MVSModule(L.LightningModule):
    """Training, validation and test loops for a multi-view stereo network.

    Args:
        net: network with the ``PyramidMVSNet`` call contract (see ``mscvp_lit.types.NetworkOutput``).
        loss: module ``(output, depth_gt, mask) -> {"total": ..., <term>: ...}``.
        optimizer: partial optimiser factory taking ``params``.
        scheduler: partial LR-scheduler factory taking ``optimizer`` (or None).
        test_num_levels: pyramid levels used by ``test_step`` (None: the network's ``num_levels``, its
            training value; the released eval.sh scripts use 5).
        test_batchnorm: how BatchNorm normalises in ``validation_step`` and ``test_step``: "batch" (each
            sample's level volumes supply the statistics, as in training at batch size 1 and as the
            released eval.py scripts normalise; a batch of several samples is run one sample at a time,
            so that samples never share statistics) or "running" (running statistics).
        stop_on_nonfinite_loss: raise on a non-finite loss or gradient; otherwise skip the batch with a warning.
        thresholds: error thresholds of the ``thres<t><unit>`` metrics.
        unit: unit suffix of those metric names ("mm" on DTU).
        compile: ``torch.compile`` the network's hot paths (``net.compile_hot_paths``) when the trainer
            sets the model up; True, or a dict of ``torch.compile`` options. Worth it on GPUs for long runs.
    """

    def __init__(
        self,
        net: nn.Module,
        loss: nn.Module,
        optimizer: Callable[..., torch.optim.Optimizer],
        scheduler: Callable[..., Any] | None = None,
        test_num_levels: int | None = None,
        test_batchnorm: str = "batch",
        stop_on_nonfinite_loss: bool = True,
        thresholds: tuple[float, ...] = (2.0, 4.0, 8.0),
        unit: str = "mm",
        compile: bool | dict[str, Any] = False,
    ) -> None:
        super().__init__()
        if test_batchnorm not in BATCHNORM_MODES:
            raise ValueError(f"model.test_batchnorm must be one of {BATCHNORM_MODES}, got {test_batchnorm!r}")
        plan_levels = len(getattr(net, "plan", ()))
        if test_num_levels is not None and test_num_levels < plan_levels:
            raise ValueError(
                f"model.test_num_levels={test_num_levels} is smaller than the plan's {plan_levels} levels"
            )
        _check_level_weights(net, loss)
        thresholds = tuple(float(t) for t in thresholds)
        # plain types only, so that checkpoints load with torch.load(weights_only=True)
        self.save_hyperparameters(
            {
                "test_num_levels": test_num_levels,
                "test_batchnorm": test_batchnorm,
                "stop_on_nonfinite_loss": bool(stop_on_nonfinite_loss),
                "thresholds": list(thresholds),
                "unit": str(unit),
            },
            logger=False,
        )
        self.net = net
        self.loss_fn = loss
        self.optimizer_factory = optimizer
        self.scheduler_factory = scheduler
        self.test_num_levels = (
            int(test_num_levels) if test_num_levels is not None else getattr(net, "num_levels", None)
        )
        self.test_batchnorm = test_batchnorm
        self.stop_on_nonfinite_loss = stop_on_nonfinite_loss
        self.val_metrics = PyramidDepthMetrics("val", thresholds, unit)
        self.test_metrics = PyramidDepthMetrics("test", thresholds, unit)
        self.test_seconds = 0.0
        self.compile_options = dict(compile) if isinstance(compile, Mapping) else ({} if compile else None)
        self.compiled_modules: list[str] = []
        self.test_views = 0
        self.skipped_batches = 0
        self.val_stages = StageAccumulator()

    # ------------------------------------------------------------------ forward
    def forward(
        self, batch: MVSBatch, num_levels: int | None = None, batchnorm: str | None = None
    ) -> NetworkOutput:
        return forward_batch(self.net, batch, num_levels, batchnorm)

    def evaluate(self, batch: MVSBatch, num_levels: int | None = None) -> NetworkOutput:
        """The network's output at validation and test, with BatchNorm as ``test_batchnorm`` says."""
        mode = self.test_batchnorm
        if mode == "running" or batch["images"].shape[0] == 1:
            return self(batch, num_levels, mode)
        return concatenate_outputs(  # samples never share batch statistics
            [self(sample, num_levels, mode) for sample in split_batch(batch)]  # type: ignore[arg-type]
        )

    # ------------------------------------------------------------------ training
    def training_step(self, batch: MVSBatch, batch_idx: int) -> Tensor | None:
        output = self(batch)
        terms = self.loss_fn(output, batch["depth"], batch["mask"])
        total = terms["total"]
        if not torch.isfinite(total):
            self._non_finite("loss", batch, terms)
            return None
        batch_size = batch["images"].shape[0]
        for name, value in terms.items():
            key = "train/loss" if name == "total" else f"train/loss_{name}"
            # averaged over processes, so a DDP run logs the loss of its global batch
            self.log(key, value.detach(), prog_bar=name == "total", batch_size=batch_size, sync_dist=True)
        stats = stage_statistics(output["levels"], batch["depth_min"], batch["depth_max"])
        self._log_stages("train", stats, batch_size)
        return total

    def _log_stages(self, split: str, stats: list[StageStatistics], batch_size: int) -> None:
        for index, stage in enumerate(stats):
            for name in ("entropy", "band", "band_rel"):
                self.log(
                    f"{split}/stage{index}/{name}",
                    float(getattr(stage, name)),
                    batch_size=batch_size,
                    sync_dist=split != "train",
                )

    def on_train_epoch_start(self) -> None:
        optimizer = self.optimizers(use_pl_optimizer=False)
        if isinstance(optimizer, torch.optim.Optimizer):
            self.log("train/lr", float(optimizer.param_groups[0]["lr"]), on_step=False, on_epoch=True)

    def on_before_optimizer_step(self, optimizer: torch.optim.Optimizer) -> None:
        bad = [
            n for n, p in self.named_parameters() if p.grad is not None and not torch.isfinite(p.grad).all()
        ]
        if not bad:
            return
        message = (
            f"non-finite gradient at step {self.global_step} in {len(bad)} parameter(s), first: {bad[0]}"
        )
        if self.stop_on_nonfinite_loss:
            raise NonFiniteLossError(message + "; stopping so that no checkpoint gets NaN weights.")
        warnings.warn(message + "; the step is skipped.", stacklevel=1)
        self.skipped_batches += 1
        for p in self.parameters():
            p.grad = None

    def _non_finite(self, what: str, batch: MVSBatch, terms: dict[str, Tensor]) -> None:
        bad_terms = [k for k, v in terms.items() if not torch.isfinite(v).all()]
        message = (
            f"non-finite {what} at step {self.global_step} (batch: {describe_batch(batch)}; "
            f"non-finite terms: {', '.join(bad_terms)}; loss recipe: {type(self.loss_fn).__name__})"
        )
        hint = str(getattr(self.loss_fn, "non_finite_hint", "")).strip().rstrip(".")
        if hint:  # the loss says what usually causes it
            message += f". {hint}"
        if self.stop_on_nonfinite_loss:
            raise NonFiniteLossError(
                message + ". Stopping; set stop_on_nonfinite_loss=false to skip such batches."
            )
        warnings.warn(message + "; the batch is skipped.", stacklevel=1)
        self.skipped_batches += 1

    # ------------------------------------------------------------------ validation
    def validation_step(self, batch: MVSBatch, batch_idx: int) -> TestStepOutput | None:
        """Logs the validation loss, metrics and stage statistics; returns the detached depth, confidence
        and per-level ranges (what the validation preview callback draws)."""
        if "depth" not in batch:  # nothing to score: do not run the network for it
            return None
        output = self.evaluate(batch)
        batch_size = batch["images"].shape[0]
        terms = self.loss_fn(output, batch["depth"], batch["mask"])
        self.log("val/loss", terms["total"].detach(), batch_size=batch_size, sync_dist=True)
        self.val_metrics.update(
            output["depth"], [lv["depth"] for lv in output["levels"]], batch["depth"], batch["mask"]
        )
        self.val_stages.update(
            stage_statistics(output["levels"], batch["depth_min"], batch["depth_max"]), batch_size
        )
        return step_result(output)

    def on_validation_epoch_end(self) -> None:
        self._log_metrics(self.val_metrics)
        stats = self.val_stages.compute()
        self.val_stages.reset()
        if not stats:
            return
        for index, stage in enumerate(stats):
            for name in ("entropy", "band", "band_rel"):
                self.log(f"val/stage{index}/{name}", float(getattr(stage, name)), sync_dist=True)
        collapsed = collapsed_stages(stats)
        sanity = self._trainer is not None and self.trainer.sanity_checking
        if collapsed and not sanity:
            entropies = ", ".join(f"stage{i} {stats[i].entropy:.4f}" for i in collapsed)
            warnings.warn(
                f"step {self.global_step}: the softmax of {entropies} has collapsed (mean validation "
                f"entropy < {COLLAPSE_ENTROPY} over the whole pass): such a stage passes almost no "
                "gradient and usually predicts a depth prior; check that the network uses its sources "
                "(python -m mscvp_lit.diagnose sources) and see experiments/README.md, "
                '"Learning on real hand-held frames", for a loss that keeps the distributions wide '
                "(model/loss=scale_free)",
                stacklevel=1,
            )

    # ------------------------------------------------------------------ test
    def on_test_epoch_start(self) -> None:
        self.test_seconds = 0.0
        self.test_views = 0

    def test_step(self, batch: MVSBatch, batch_idx: int) -> TestStepOutput:
        if self.device.type == "cuda":
            torch.cuda.synchronize(self.device)
        start = time.perf_counter()
        output = self.evaluate(batch, num_levels=self.test_num_levels)
        if self.device.type == "cuda":
            torch.cuda.synchronize(self.device)
        self.test_seconds += time.perf_counter() - start
        self.test_views += batch["images"].shape[0]
        if "depth" in batch:
            self.test_metrics.update(
                output["depth"], [lv["depth"] for lv in output["levels"]], batch["depth"], batch["mask"]
            )
        result = step_result(output)
        if "unseen_fraction" in output:  # the pair list's fault when high: no source sees those pixels
            result["unseen_fraction"] = output["unseen_fraction"].detach()
            self.log(
                "test/unseen_fraction",
                result["unseen_fraction"].float().mean(),
                batch_size=batch["images"].shape[0],
                on_epoch=True,
                on_step=False,
            )
        return result

    def on_test_epoch_end(self) -> None:
        self._log_metrics(self.test_metrics)

    @property
    def test_seconds_per_view(self) -> float | None:
        return self.test_seconds / self.test_views if self.test_views else None

    def _log_metrics(self, metrics: PyramidDepthMetrics) -> None:
        if metrics.final.update_count == 0:
            return
        values = metrics.compute()
        for key, value in values.items():
            self.log(key, value, sync_dist=False)
        metrics.reset()

    # ------------------------------------------------------------------ optimisation
    def configure_model(self) -> None:
        """Compile the network's hot paths once, when the trainer sets the model up (``compile``)."""
        if self.compile_options is None or self.compiled_modules:
            return
        compile_hot_paths = getattr(self.net, "compile_hot_paths", None)
        if compile_hot_paths is None:
            raise TypeError(f"model.compile is set but {type(self.net).__name__} has no compile_hot_paths()")
        self.compiled_modules = compile_hot_paths(**self.compile_options)

    def configure_optimizers(self) -> Any:
        optimizer = self.optimizer_factory(params=self.parameters())
        if self.scheduler_factory is None:
            return optimizer
        scheduler = self.scheduler_factory(optimizer=optimizer)
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": scheduler, "interval": "epoch"}}
