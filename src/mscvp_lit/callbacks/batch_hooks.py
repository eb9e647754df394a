"""Lightning's batch-end hooks written once: a callback that acts on finished test or validation batches
overrides :meth:`BatchEndHooks.test_batch_done` / :meth:`BatchEndHooks.validation_batch_done` and gets
the batch's parts as one :class:`BatchEnd`."""

from __future__ import annotations

from typing import Any, NamedTuple

import lightning as L


class BatchEnd(NamedTuple):
    """What Lightning hands a batch-end hook: the step's outputs, the batch and its indices."""

    outputs: Any
    batch: Any
    batch_idx: int
    dataloader_idx: int = 0


class BatchEndHooks(L.Callback):
    """Forwards ``on_test_batch_end`` / ``on_validation_batch_end`` to the two methods below (no-ops
    here). A subclass of another callback class lists this one first (``class P(BatchEndHooks, Bar)``)."""

    def on_test_batch_end(
        self,
        trainer: L.Trainer,
        pl_module: L.LightningModule,
        outputs: Any,
        batch: Any,
        batch_idx: int,
        dataloader_idx: int = 0,
    ) -> None:
        self.test_batch_done(trainer, BatchEnd(outputs, batch, batch_idx, dataloader_idx))

    def on_validation_batch_end(
        self,
        trainer: L.Trainer,
        pl_module: L.LightningModule,
        outputs: Any,
        batch: Any,
        batch_idx: int,
        dataloader_idx: int = 0,
    ) -> None:
        self.validation_batch_done(trainer, BatchEnd(outputs, batch, batch_idx, dataloader_idx))

    def test_batch_done(self, trainer: L.Trainer, end: BatchEnd) -> None:
        """One test batch has finished."""

    def validation_batch_done(self, trainer: L.Trainer, end: BatchEnd) -> None:
        """One validation batch has finished."""
