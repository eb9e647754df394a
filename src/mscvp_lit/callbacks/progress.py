"""Progress that shows wherever the output goes: Rich's bar on a terminal, plain lines otherwise.

Rich only renders on a terminal, so a run whose output goes to a log file or a cluster job used to
print nothing for a whole epoch. :func:`progress_bar` picks :class:`PlainProgress` there: one line
every ``every_n_steps`` training steps or ``every_s`` seconds (step, loss, it/s, ETA), one per
validation with its metrics, and one every ``every_n_steps`` test batches.
"""

from __future__ import annotations

import math
import sys
import time
from datetime import timedelta
from typing import Any, TextIO

import lightning as L
from lightning.pytorch.callbacks import ProgressBar, RichProgressBar

from mscvp_lit.callbacks.batch_hooks import BatchEnd, BatchEndHooks


def progress_bar(
    leave: bool = True, every_n_steps: int = 50, every_s: float = 60.0, stream: TextIO | None = None
) -> ProgressBar:
    """:class:`RichProgressBar` when ``stream`` (stdout) is a terminal, else :class:`PlainProgress`."""
    stream = stream if stream is not None else sys.stdout
    if stream.isatty():
        return RichProgressBar(leave=leave)
    return PlainProgress(every_n_steps=every_n_steps, every_s=every_s, stream=stream)


def _duration(seconds: float) -> str:
    return str(timedelta(seconds=round(seconds))) if math.isfinite(seconds) else "?"


def _loss_of(outputs: Any) -> float | None:
    value = outputs.get("loss") if isinstance(outputs, dict) else outputs
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError, RuntimeError):
        return None


class PlainProgress(BatchEndHooks, ProgressBar):
    """Plain progress lines (no terminal control characters), for output that is not a terminal."""

    def __init__(self, every_n_steps: int = 50, every_s: float = 60.0, stream: TextIO | None = None) -> None:
        super().__init__()
        if every_n_steps < 1 or every_s <= 0:
            raise ValueError(
                f"PlainProgress: every_n_steps={every_n_steps} and every_s={every_s} must be > 0"
            )
        self.every_n_steps = every_n_steps
        self.every_s = every_s
        self.stream = stream
        self._enabled = True
        self._start = 0.0
        self._start_step = 0
        self._last_print = 0.0

    def disable(self) -> None:
        self._enabled = False

    def enable(self) -> None:
        self._enabled = True

    @property
    def is_enabled(self) -> bool:
        return self._enabled

    def _write(self, trainer: L.Trainer, line: str) -> None:
        if self._enabled and trainer.is_global_zero:
            print(line, file=self.stream if self.stream is not None else sys.stdout, flush=True)

    def on_train_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self._start = self._last_print = time.monotonic()
        self._start_step = trainer.global_step
        total = trainer.estimated_stepping_batches
        self._write(
            trainer, f"training: {total if math.isfinite(total) else '?'} steps, epochs {trainer.max_epochs}"
        )

    def train_line(self, trainer: L.Trainer, loss: float | None, now: float) -> str:
        """``epoch E step S/T loss L X it/s ETA H:MM:SS``."""
        step, total = trainer.global_step, trainer.estimated_stepping_batches
        rate = (step - self._start_step) / max(now - self._start, 1e-9)
        eta = (total - step) / rate if rate > 0 and math.isfinite(total) else math.inf
        shown_total = int(total) if math.isfinite(total) else "?"
        loss_text = "n/a" if loss is None else f"{loss:.4f}"
        return (
            f"epoch {trainer.current_epoch} step {step}/{shown_total} loss {loss_text} "
            f"{rate:.2f} it/s ETA {_duration(eta)}"
        )

    def on_train_batch_end(
        self, trainer: L.Trainer, pl_module: L.LightningModule, outputs: Any, batch: Any, batch_idx: int
    ) -> None:
        now = time.monotonic()
        step = trainer.global_step
        if step % self.every_n_steps == 0 or now - self._last_print >= self.every_s:
            self._last_print = now
            self._write(trainer, self.train_line(trainer, _loss_of(outputs), now))

    def on_validation_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.sanity_checking:
            return
        metrics = {
            k: float(v)
            for k, v in trainer.callback_metrics.items()
            if k.startswith("val/") and "/stage" not in k and getattr(v, "numel", lambda: 1)() == 1
        }
        shown = " ".join(f"{k} {v:.4f}" for k, v in sorted(metrics.items()))
        self._write(trainer, f"validation at step {trainer.global_step}: {shown or 'no metrics'}")

    def test_batch_done(self, trainer: L.Trainer, end: BatchEnd) -> None:
        counts = trainer.num_test_batches
        total = counts[end.dataloader_idx] if end.dataloader_idx < len(counts) else math.inf
        done = end.batch_idx + 1
        if done % self.every_n_steps == 0 or done == total:
            shown = int(total) if math.isfinite(total) else "?"
            self._write(trainer, f"test batch {done}/{shown}")

    def on_train_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        elapsed = time.monotonic() - self._start
        self._write(trainer, f"training done: step {trainer.global_step} in {_duration(elapsed)}")
