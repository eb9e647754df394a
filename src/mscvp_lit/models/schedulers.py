"""Learning-rate schedules beyond torch's own (the module steps them once per epoch)."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch.optim.lr_scheduler import LambdaLR


class WarmupMultiStepLR(LambdaLR):
    """torch's ``MultiStepLR`` after a linear warm-up: the learning rate times

    ``warmup(e) * gamma ** (number of milestones <= e)``, ``warmup(e) = s + (1 - s) * min(e, W) / W``

    for epoch ``e``, ``s = warmup_start_factor`` and ``W = warmup_epochs``: with s = 0.1 and W = 3 the
    factors of epochs 0, 1, 2 are 0.1, 0.4, 0.7, then 1 until the first milestone. ``warmup_epochs=0``
    is ``MultiStepLR``. It takes ``MultiStepLR``'s arguments, so a config can swap one for the other by
    its ``_target_`` and add the warm-up keys.
    """

    def __init__(
        self,
        optimizer: torch.optim.Optimizer,
        milestones: Sequence[int],
        gamma: float = 0.1,
        warmup_epochs: int = 3,
        warmup_start_factor: float = 0.1,
        last_epoch: int = -1,
    ) -> None:
        if warmup_epochs < 0:
            raise ValueError(f"warmup_epochs must be >= 0, got {warmup_epochs}")
        if not 0.0 < warmup_start_factor <= 1.0:
            raise ValueError(f"warmup_start_factor must be in (0, 1], got {warmup_start_factor}")
        self.milestones = sorted(int(m) for m in milestones)
        self.gamma = float(gamma)
        self.warmup_epochs = int(warmup_epochs)
        self.warmup_start_factor = float(warmup_start_factor)
        super().__init__(optimizer, self.factor, last_epoch=last_epoch)

    def factor(self, epoch: int) -> float:
        """The multiplier of the base learning rate at ``epoch``."""
        decay = self.gamma ** sum(1 for m in self.milestones if m <= epoch)
        if self.warmup_epochs == 0 or epoch >= self.warmup_epochs:
            return decay
        start = self.warmup_start_factor
        return (start + (1.0 - start) * epoch / self.warmup_epochs) * decay
