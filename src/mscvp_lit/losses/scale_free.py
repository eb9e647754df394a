"""A depth-scale-free loss: every term is invariant to the unit of depth.

The paper's regression is in depth units and its cross-entropy is not, so their balance depends on the
scene's depth scale (about 100 against 70 on DTU-scale scenes, about 4000 against 130 on a metres-deep
hand-held scene), and a regression on the softmax expectation alone is minimised by a confident guess
whose one-hot softmax passes no gradient (experiments/README.md, "Learning on real hand-held frames").
``ScaleFreeLoss`` measures the regression in units of the sample's depth range and puts a
classification term on EVERY level, with a Laplacian target whose spread is a number of the pixel's
hypothesis intervals: its gradient on the logits, ``p - target``, does not vanish when the softmax is
confidently wrong, and its optimum is a distribution as wide as the target, not a one-hot one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor

from mscvp_lit.losses.levels import has_auf
from mscvp_lit.losses.recipes import MVSLoss
from mscvp_lit.losses.terms import (
    DEFAULT_MAX_FOCAL_WEIGHT,
    confidence_loss,
    masked_mean,
    stereo_focal_loss,
    unimodal_target,
)
from mscvp_lit.types import LevelOutput


def hypothesis_spacing(hypotheses: Tensor) -> Tensor:
    """Mean distance between neighbouring hypotheses [B,h,w] of ``hypotheses`` [B,D,h,w] (no gradient).

    A single hypothesis has no spacing: the result is then all zeros.
    """
    if hypotheses.shape[1] < 2:
        return hypotheses.new_zeros(hypotheses.shape[:1] + hypotheses.shape[2:])
    return (hypotheses[:, 1:] - hypotheses[:, :-1]).detach().abs().mean(dim=1)


def laplacian_target(hypotheses: Tensor, depth_gt: Tensor, sigma: Tensor) -> Tensor:
    """``unimodal_target``'s ``softmax_d(-|h_d - d_gt| / sigma)`` [B,D,h,w], with the distances taken
    relative to the nearest hypothesis first (the same distribution), so that a spread of ~0 (a band of
    equal hypotheses) gives a one-hot target instead of ``softmax(-inf, ..., -inf) = NaN``.

    Args:
        hypotheses: [B,D,h,w]; depth_gt: [B,h,w]; sigma: [B,h,w] > 0.
    """
    distance = (hypotheses - depth_gt.unsqueeze(1)).abs()
    distance = distance - distance.detach().amin(dim=1, keepdim=True)
    return unimodal_target(distance, torch.zeros_like(depth_gt), sigma)


def sample_depth_range(levels: list[LevelOutput]) -> Tensor:
    """Per-sample depth range [B] (no gradient): the span of the coarsest level's hypotheses, which
    cover the view's whole range (DHS1); what ``ScaleFreeLoss`` measures the regression in."""
    hypotheses = levels[0]["hypotheses"].detach()
    flat = hypotheses.flatten(1)
    return flat.amax(dim=1) - flat.amin(dim=1)


class ScaleFreeLoss(MVSLoss):
    """Depth-scale-free training loss for data that is not DTU (the default of data=blendedmvs and
    data=mvsnet_folder).

    ``total = sum_i w_i * (lambda_regression * R_i + lambda_class * C_i) + lambda_c * sum_a L_C^a``:

    - ``R_i`` (``stage{i}_reg``): mean over valid pixels of ``|d_i - d_gt| / range``, ``range`` the
      sample's depth range (``sample_depth_range``);
    - ``C_i`` (``stage{i}_class``): stereo focal loss (``focal_gamma = 0``: cross-entropy) of the level's
      log-softmax against ``unimodal_target`` with spread ``sigma = target_intervals * spacing``,
      ``spacing`` the pixel's hypothesis interval; at an AUF level the spread is multiplied by the AUF
      head's ``auf_sigma / auf_reference_sigma`` (its spread relative to the one at full confidence,
      the head's ``beta_init``), so the confidence still widens the target where it is low;
    - ``L_C^a`` (``stage{a}_confidence``): ``mean(-log f)`` at the AUF levels, as in the paper.

    Scaling every depth (ground truth, hypotheses, estimates, AUF spread and reference) by the same
    factor leaves every term unchanged.

    Args:
        level_weights: coarsest first; None = 1 each.
        lambda_regression: weight of the range-normalised regression.
        lambda_class: weight of the classification term.
        lambda_c: weight of the AUF confidence loss.
        target_intervals: spread of the target in hypothesis intervals (> 0).
        focal_gamma: focal exponent of the classification term (0: cross-entropy).
        max_focal_weight: cap of the focal weight.
        auf_reference_sigma: the AUF spread that counts as one ``target_intervals`` (> 0), in the AUF
            head's units; null ignores the AUF spread (the target is ``target_intervals`` wide there too).
        min_depth: valid = mask & (gt > min_depth).
    """

    non_finite_hint = " Check that every sample has a positive depth range (depth_max > depth_min)."

    def __init__(
        self,
        level_weights: Sequence[float] | None = (0.5, 1.0, 2.0),
        lambda_regression: float = 10.0,
        lambda_class: float = 1.0,
        lambda_c: float = 1.0,
        target_intervals: float = 1.0,
        focal_gamma: float = 0.0,
        max_focal_weight: float = DEFAULT_MAX_FOCAL_WEIGHT,
        auf_reference_sigma: float | None = 9.0,
        min_depth: float = 0.0,
    ) -> None:
        super().__init__(level_weights, min_depth)
        if not target_intervals > 0.0:
            raise ValueError(f"model.loss.target_intervals must be > 0, got {target_intervals}")
        if auf_reference_sigma is not None and not auf_reference_sigma > 0.0:
            raise ValueError(f"model.loss.auf_reference_sigma must be > 0 or null, got {auf_reference_sigma}")
        if not math.isfinite(focal_gamma):
            raise ValueError(f"model.loss.focal_gamma must be finite, got {focal_gamma}")
        for name, value in (
            ("lambda_regression", lambda_regression),
            ("lambda_class", lambda_class),
            ("lambda_c", lambda_c),
        ):
            if not value >= 0.0:
                raise ValueError(f"model.loss.{name} must be >= 0, got {value}")
        self.lambda_regression = float(lambda_regression)
        self.lambda_class = float(lambda_class)
        self.lambda_c = float(lambda_c)
        self.target_intervals = float(target_intervals)
        self.focal_gamma = float(focal_gamma)
        self.max_focal_weight = float(max_focal_weight)
        self.auf_reference_sigma = None if auf_reference_sigma is None else float(auf_reference_sigma)

    def target_spread(self, level: LevelOutput, index: int) -> Tensor:
        """The target's spread [B,h,w] in depth units (see the class docstring)."""
        sigma = self.target_intervals * hypothesis_spacing(level["hypotheses"])
        if self.auf_reference_sigma is not None and has_auf(level, index):
            sigma = sigma * (level["auf_sigma"] / self.auf_reference_sigma)  # type: ignore[typeddict-item]
        # a degenerate band (all hypotheses equal) keeps a finite, one-hot target
        return sigma.clamp_min(torch.finfo(sigma.dtype).tiny)

    def target(self, level: LevelOutput, index: int, depth_gt: Tensor) -> Tensor:
        """The classification target [B,D,h,w] of level ``index`` for ``depth_gt`` [B,h,w]."""
        return laplacian_target(level["hypotheses"], depth_gt, self.target_spread(level, index))

    def compute(
        self, levels: list[LevelOutput], ground_truth: list[tuple[Tensor, Tensor]]
    ) -> dict[str, Tensor]:
        weights = self.weights_for(len(levels))
        depth_range = sample_depth_range(levels)
        if not bool((depth_range > 0).all()):
            raise ValueError(
                f"ScaleFreeLoss needs a positive depth range per sample, got {depth_range.tolist()} "
                "(the span of the coarsest level's hypotheses): check depth_min < depth_max in the data"
            )
        terms: dict[str, Tensor] = {}
        weighted, confidence = [], []
        for index, (level, (gt, valid)) in enumerate(zip(levels, ground_truth)):
            scale = depth_range.to(level["depth"].dtype).view(-1, 1, 1)
            regression = masked_mean((level["depth"] - gt).abs() / scale, valid)
            target = self.target(level, index, torch.where(valid, gt, 0.0))
            classification = stereo_focal_loss(
                F.log_softmax(level["logits"], dim=1),
                target,
                valid,
                self.focal_gamma,
                self.max_focal_weight,
            )
            terms[f"stage{index}_reg"] = regression
            terms[f"stage{index}_class"] = classification
            weighted.append(
                weights[index] * (self.lambda_regression * regression + self.lambda_class * classification)
            )
            if has_auf(level, index):
                conf = confidence_loss(level["auf_confidence"], valid)  # type: ignore[typeddict-item]
                terms[f"stage{index}_confidence"] = conf
                confidence.append(conf)
        total = sum(weighted) + self.lambda_c * sum(confidence)
        return {"total": total, **terms}  # type: ignore[dict-item]
