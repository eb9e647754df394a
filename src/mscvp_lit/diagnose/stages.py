"""Per-stage statistics of a network output: how peaked each stage's distribution is and how wide
its hypothesis band.

A stage whose softmax has collapsed onto one hypothesis (normalised entropy near 0) passes almost no
gradient to its logits and, in a cascade, hands the next stage a band too narrow to move the depth
(experiments/README.md, "Learning on real hand-held frames"). These numbers make that visible in the
training logs (``train/stage<i>/entropy``, ``.../band``, ``.../band_rel``) and in
``python -m mscvp_lit.diagnose sources``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

from mscvp_lit.types import LevelOutput

# a stage whose mean validation entropy stays below this for a whole pass has collapsed
COLLAPSE_ENTROPY = 0.02


@dataclass(frozen=True)
class StageStatistics:
    """One stage of one batch (means over the batch's pixels).

    entropy:  normalised entropy of the softmax over the hypotheses, in [0, 1] (1 = uniform).
    band:     width of the hypothesis band (largest minus smallest hypothesis), in depth units.
    band_rel: the same in units of the sample's depth range (``depth_max - depth_min``).
    """

    entropy: float
    band: float
    band_rel: float


def normalised_entropy(prob: Tensor) -> Tensor:
    """Entropy of ``prob`` [B,D,h,w] over D divided by log D, per pixel [B,h,w]; 0 when D = 1."""
    if prob.dim() != 4:
        raise ValueError(f"prob must be [B,D,h,w], got shape {tuple(prob.shape)}")
    if prob.shape[1] < 2:
        return prob.new_zeros(prob.shape[:1] + prob.shape[2:])
    nats = -(prob * prob.clamp_min(torch.finfo(prob.dtype).tiny).log()).sum(dim=1)
    return nats / math.log(prob.shape[1])


def band_width(hypotheses: Tensor) -> Tensor:
    """Largest minus smallest hypothesis per pixel [B,h,w] of ``hypotheses`` [B,D,h,w]."""
    if hypotheses.dim() != 4:
        raise ValueError(f"hypotheses must be [B,D,h,w], got shape {tuple(hypotheses.shape)}")
    return hypotheses.amax(dim=1) - hypotheses.amin(dim=1)


@torch.no_grad()
def stage_statistics(
    levels: list[LevelOutput], depth_min: Tensor, depth_max: Tensor
) -> list[StageStatistics]:
    """Statistics of every stage, coarsest first.

    Args:
        levels: the network output's levels (``NetworkOutput["levels"]``).
        depth_min, depth_max: [B] the samples' depth ranges.
    """
    span = (depth_max - depth_min).detach().double()
    if not bool((span > 0).all()):
        raise ValueError(f"depth_max must exceed depth_min for every sample, got spans {span.tolist()}")
    result = []
    for level in levels:
        prob, hypotheses = level["prob"].detach(), level["hypotheses"].detach()
        width = band_width(hypotheses).double()
        relative = width / span.to(width.device).view(-1, 1, 1)
        result.append(
            StageStatistics(
                entropy=float(normalised_entropy(prob.float()).mean()),
                band=float(width.mean()),
                band_rel=float(relative.mean()),
            )
        )
    return result


class StageAccumulator:
    """Means of ``StageStatistics`` over many batches (one validation pass), weighted by batch size."""

    def __init__(self) -> None:
        self.sums: list[list[float]] = []
        self.count = 0

    def update(self, stats: list[StageStatistics], batch_size: int = 1) -> None:
        if self.sums and len(stats) != len(self.sums):
            raise ValueError(f"a batch with {len(stats)} stages after batches with {len(self.sums)}")
        if not self.sums:
            self.sums = [[0.0, 0.0, 0.0] for _ in stats]
        for total, stage in zip(self.sums, stats):
            total[0] += stage.entropy * batch_size
            total[1] += stage.band * batch_size
            total[2] += stage.band_rel * batch_size
        self.count += batch_size

    def compute(self) -> list[StageStatistics]:
        if self.count == 0:
            return []
        return [StageStatistics(*(value / self.count for value in total)) for total in self.sums]

    def reset(self) -> None:
        self.sums, self.count = [], 0


def collapsed_stages(stats: list[StageStatistics], threshold: float = COLLAPSE_ENTROPY) -> list[int]:
    """Indices of the stages whose entropy is below ``threshold``."""
    return [index for index, stage in enumerate(stats) if stage.entropy < threshold]
