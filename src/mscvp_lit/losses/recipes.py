"""Loss recipes: ``loss_fn(output, depth_gt, mask) -> {"total": ..., "<term>": ...}``.

- ``CVPLoss``:   CVP-MVSNet, smooth L1 at every level, equal weights, valid = gt > 425.
- ``ReleasedLoss``:  the released MSCVP-MVSNet training recipe (``train_final.py``), numerics included.
- ``PaperLoss``: the MSCVP-MVSNet paper's loss (eq. 6) in a numerically stable form; the default.

Term names: ``stage{i}_sl1`` at every level, ``stage{i}_focal`` and ``stage{i}_confidence`` at every
level that carries AUF outputs (``auf_confidence`` and ``auf_sigma``); ``i`` counts from the coarsest
level (0), as in ``NetworkOutput["levels"]`` and the plan. The terms are unweighted; ``total`` combines
them.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from mscvp_lit.losses.levels import (
    check_gt_pyramid,
    check_level,
    downsample_gt,
    has_auf,
    resolve_level_weights,
)
from mscvp_lit.losses.regression import check_regression, regression_loss
from mscvp_lit.losses.terms import (
    DEFAULT_MAX_FOCAL_WEIGHT,
    confidence_loss,
    confidence_loss_released,
    stereo_focal_loss,
    stereo_focal_loss_released,
    unimodal_target,
)
from mscvp_lit.types import LevelOutput, NetworkOutput


class NonFiniteLossWarning(RuntimeWarning):
    """A loss term became NaN or infinite."""


def _require(level: LevelOutput, index: int, key: str, recipe: str) -> Tensor:
    if key not in level:
        raise KeyError(
            f"{recipe} needs '{key}' at level {index} (an AUF level), but the network output lacks it"
        )
    return level[key]  # type: ignore[literal-required]


class MVSLoss(nn.Module):
    """Shared machinery: per-level ground truth, level weights and a one-time non-finite warning.

    Args:
        level_weights: one weight per level, COARSEST FIRST; None = 1.0 each. Its length must be the
            number of levels the network trains (``resolve_level_weights``).
        min_depth: a ground-truth pixel is valid where ``mask`` is True and ``depth > min_depth``.
        gt_pyramid: how the ground truth reaches each level's size, ``nearest`` or the released
            ``bicubic`` rule (``losses.levels.downsample_gt``).
        regression: the per-level regression term, ``smooth_l1`` | ``l1`` | ``l1_sum``
            (``losses.regression``); logged as ``stage{i}_sl1`` whichever it is.
    """

    non_finite_hint = ""

    def __init__(
        self,
        level_weights: Sequence[float] | None,
        min_depth: float,
        gt_pyramid: str = "nearest",
        regression: str = "smooth_l1",
    ) -> None:
        super().__init__()
        self.gt_pyramid = check_gt_pyramid(gt_pyramid)
        self.regression = check_regression(regression)
        self.level_weights = None if level_weights is None else [float(w) for w in level_weights]
        if self.level_weights is not None and not self.level_weights:
            raise ValueError("level_weights is empty; give one weight per level, coarsest first, or null")
        self.min_depth = float(min_depth)
        self._warned_non_finite = False

    def forward(self, output: NetworkOutput, depth_gt: Tensor, mask: Tensor) -> dict[str, Tensor]:
        """Loss terms for one batch.

        Args:
            output:   the network output (levels coarsest first).
            depth_gt: [B,H,W] ground-truth depth at the input resolution.
            mask:     [B,H,W] bool, valid ground truth.

        Returns:
            ``{"total": 0-d tensor, "<term>": 0-d tensor, ...}``.
        """
        levels = output["levels"]
        ground_truth = self.level_ground_truth(levels, depth_gt, mask)
        terms = self.compute(levels, ground_truth)
        self.warn_if_non_finite(terms)
        return terms

    def compute(
        self, levels: list[LevelOutput], ground_truth: list[tuple[Tensor, Tensor]]
    ) -> dict[str, Tensor]:
        raise NotImplementedError

    def extra_repr(self) -> str:
        return ", ".join(
            f"{k}={v}" for k, v in vars(self).items() if not k.startswith("_") and k != "training"
        )

    def weights_for(self, num_levels: int) -> list[float]:
        return resolve_level_weights(self.level_weights, num_levels)

    def level_regressions(
        self, levels: list[LevelOutput], ground_truth: list[tuple[Tensor, Tensor]]
    ) -> list[Tensor]:
        """The depth regression (``self.regression``) of every level over its valid pixels, coarsest
        first: the ``stage<i>_sl1`` terms."""
        return [
            regression_loss(self.regression, level["depth"], gt, valid)
            for level, (gt, valid) in zip(levels, ground_truth)
        ]

    def level_ground_truth(
        self, levels: list[LevelOutput], depth_gt: Tensor, mask: Tensor
    ) -> list[tuple[Tensor, Tensor]]:
        """(depth [B,h,w] in the level's dtype, valid [B,h,w] bool) for every level, coarsest first."""
        if not levels:
            raise ValueError("the network output has no levels")
        if depth_gt.dim() != 3:
            raise ValueError(f"depth_gt must be [B,H,W], got shape {tuple(depth_gt.shape)}")
        if mask.shape != depth_gt.shape or mask.dtype != torch.bool:
            raise ValueError(
                f"mask must be a bool tensor shaped like depth_gt {tuple(depth_gt.shape)}, "
                f"got {mask.dtype} {tuple(mask.shape)}"
            )
        result = []
        for index, level in enumerate(levels):
            check_level(level, index)
            estimate = level["depth"]
            if estimate.shape[0] != depth_gt.shape[0]:
                raise ValueError(
                    f"level {index} has batch size {estimate.shape[0]}, the ground truth {depth_gt.shape[0]}"
                )
            size = (estimate.shape[-2], estimate.shape[-1])
            gt, valid = downsample_gt(depth_gt, mask, size, self.gt_pyramid)
            # validity is decided in the ground truth's own dtype, then the depth follows the estimate
            valid = valid & (gt > self.min_depth)
            result.append((gt.to(estimate.dtype), valid))
        return result

    def warn_if_non_finite(self, terms: dict[str, Tensor]) -> None:
        """Warn once per loss instance, naming the terms, when any term is NaN or infinite."""
        if self._warned_non_finite:
            return
        names = list(terms)
        finite = torch.isfinite(torch.stack([terms[n].detach().float().reshape(()) for n in names]))
        if bool(finite.all()):
            return
        self._warned_non_finite = True
        bad = ", ".join(f"{n}={terms[n].item()}" for n, ok in zip(names, finite.tolist()) if not ok)
        warnings.warn(
            f"{type(self).__name__}: non-finite loss term(s): {bad}.{self.non_finite_hint} "
            "(reported once per loss instance)",
            NonFiniteLossWarning,
            stacklevel=3,
        )


class CVPLoss(MVSLoss):
    """CVP-MVSNet training loss: ``sum_i w_i * SL1_i`` with smooth L1 (beta 1) averaged over the valid
    pixels of each level.

    Args:
        level_weights: coarsest first; None (the CVP recipe) = 1.0 at every level.
        min_depth: valid = mask & (gt > min_depth); 425 as in CVP-MVSNet's DTU training.
        gt_pyramid, regression: see ``MVSLoss``; CVP-MVSNet's dataset resizes the ground truth with
            PIL bicubic (``bicubic``) and trains smooth L1.
    """

    def __init__(
        self,
        level_weights: Sequence[float] | None = None,
        min_depth: float = 425.0,
        gt_pyramid: str = "bicubic",
        regression: str = "smooth_l1",
    ) -> None:
        super().__init__(level_weights, min_depth, gt_pyramid, regression)

    def compute(
        self, levels: list[LevelOutput], ground_truth: list[tuple[Tensor, Tensor]]
    ) -> dict[str, Tensor]:
        weights = self.weights_for(len(levels))
        regressions = self.level_regressions(levels, ground_truth)
        terms = {f"stage{index}_sl1": sl1 for index, sl1 in enumerate(regressions)}
        total = sum(sl1 * weight for sl1, weight in zip(regressions, weights))
        return {"total": total, **terms}  # type: ignore[dict-item]


class ReleasedLoss(MVSLoss):
    """The released MSCVP-MVSNet training loss (``train_final.py``), numerics included.

    ``total = sum_i w_i * L_i`` with ``L_i = SL1_i`` at ordinary levels and, at an AUF level,
    ``L_i = lambda_focal * focal_i + lambda_regression_auf * SL1_i + lambda_confidence * conf_i``:

    - focal: ``stereo_focal_loss_released`` on the level's softmax PROBABILITIES (log_softmax applied
      again, a double softmax), target ``unimodal_target(hypotheses, gt * valid, auf_sigma)``,
      weight ``(1 - p)^-gamma``, mean over ALL pixels with invalid ones zeroed;
    - conf: ``confidence_loss_released``, ``mean(-logsigmoid(f))`` over all pixels (a double sigmoid);
    - SL1: smooth L1 (beta 1) over valid pixels, valid = mask & (gt > min_depth).

    Gradients flow through the hypotheses, the target spread and the probabilities, as in the code.
    The focal weight overflows float32 (the loss becomes inf) whenever a target probability exceeds
    0.83 at gamma 50, which is the normal state of a randomly initialised network (the released
    recipe starts from a pretrained checkpoint); the first non-finite term raises a
    ``NonFiniteLossWarning``. Use ``PaperLoss`` to train from scratch.

    Args:
        level_weights: coarsest first, [0.5, 1.0, 2.0] in the released script (which lists them finest first).
        focal_gamma: focal exponent (50).
        lambda_focal, lambda_regression_auf, lambda_confidence: the AUF level's weights (1, 1, 80).
        min_depth: 0 (valid = gt > 0).
        gt_pyramid, regression: see ``MVSLoss``; the released dataset resizes the ground truth with PIL
            bicubic and keeps what is > 0 (``bicubic``), ``train_final.py`` trains smooth L1.
    """

    non_finite_hint = (
        " The released focal weight (1 - p_gt)^-gamma overflows float32 once p_gt > 1 - 3.4e38^(-1/gamma)"
        " (0.83 at gamma 50), typically from a random start; the released recipe trains from a"
        " pretrained checkpoint. Use model/loss=paper for a stable loss."
    )

    def __init__(
        self,
        level_weights: Sequence[float] | None = (0.5, 1.0, 2.0),
        focal_gamma: float = 50.0,
        lambda_focal: float = 1.0,
        lambda_regression_auf: float = 1.0,
        lambda_confidence: float = 80.0,
        min_depth: float = 0.0,
        gt_pyramid: str = "bicubic",
        regression: str = "smooth_l1",
    ) -> None:
        super().__init__(level_weights, min_depth, gt_pyramid, regression)
        self.focal_gamma = float(focal_gamma)
        self.lambda_focal = float(lambda_focal)
        self.lambda_regression_auf = float(lambda_regression_auf)
        self.lambda_confidence = float(lambda_confidence)

    def compute(
        self, levels: list[LevelOutput], ground_truth: list[tuple[Tensor, Tensor]]
    ) -> dict[str, Tensor]:
        weights = self.weights_for(len(levels))
        regressions = self.level_regressions(levels, ground_truth)
        terms: dict[str, Tensor] = {}
        weighted = []
        for index, (level, (gt, valid)) in enumerate(zip(levels, ground_truth)):
            sl1 = terms[f"stage{index}_sl1"] = regressions[index]
            if not has_auf(level, index):
                weighted.append(sl1 * weights[index])
                continue
            hypotheses = _require(level, index, "hypotheses", "ReleasedLoss")
            prob = _require(level, index, "prob", "ReleasedLoss")
            target = unimodal_target(hypotheses, torch.where(valid, gt, 0.0), level["auf_sigma"])  # type: ignore[typeddict-item]
            focal = stereo_focal_loss_released(prob, target, valid, self.focal_gamma)
            conf = confidence_loss_released(level["auf_confidence"])  # type: ignore[typeddict-item]
            terms[f"stage{index}_focal"] = focal
            terms[f"stage{index}_confidence"] = conf
            # the released operation order: focal + sl1 * lambda_reg + conf * lambda_conf, then * w_i
            level_loss = (
                focal * self.lambda_focal + sl1 * self.lambda_regression_auf + conf * self.lambda_confidence
            )
            weighted.append(level_loss * weights[index])
        return {"total": sum(weighted), **terms}  # type: ignore[dict-item]


class PaperLoss(MVSLoss):
    """The MSCVP-MVSNet paper's loss (eq. 6), numerically stable; the default training loss.

    ``total = lambda_sf * sum_a L_SF^a + lambda_c * sum_a L_C^a + sum_i w_i * SL1_i`` where ``a`` runs
    over the AUF levels (level L-2 in the final model) and ``i`` over all levels:

    - SL1: smooth L1 (beta 1) over valid pixels (the paper writes L1; the code uses smooth L1).
    - L_SF: stereo focal loss on ``log_softmax`` of the LOGITS (a single softmax), target
      ``unimodal_target(hypotheses, gt, sigma)``, mean over valid pixels, with
      ``sigma = max(auf_sigma, min_sigma, min_sigma_intervals * spacing)`` and ``spacing`` the pixel's
      mean distance between neighbouring hypotheses (no gradient). The AUF head's spread is in depth
      units on the scale of DTU (the paper's 9..22, the code's 5..10 mm); where the hypotheses are
      sparser than that (a wide DHS2 band on a metres-deep scene: 90 mm apart at the start of training
      on hololens_mini) the target is one-hot, its focal weight hits the cap at almost every pixel and
      the focal term becomes cap x cross-entropy (2.6e4, x lambda_sf = 2.6e5 against a regression of
      2.8e3). A spread of at least one hypothesis interval keeps the target a distribution over the
      hypotheses the level actually has, so the weight stays near its AcfNet range (tens at gamma 5).
      Focal weight: ``(1 - P_gt)^-gamma`` computed in log space (``-gamma * log1p(-P_gt)``, P_gt
      clamped below 1 - eps) and clamped at ``max_focal_weight``. Choice: a clamp rather than a
      per-pixel normalisation, so the weight is the paper's exactly wherever it is <= the cap (all
      pixels of a trained network with a wide target) and pixels keep their relative emphasis; where a
      very sharp target would push it above the cap (e.g. P_gt > 0.168 at gamma 50 with the default
      1e4) it saturates, so a random start gives a large but finite loss for any gamma.
    - L_C: ``mean(-log f)`` over valid pixels (``f`` clamped at the smallest normal float).

    Args:
        level_weights: coarsest first, the paper's omega = (0.5, 1, 2).
        lambda_sf: weight of the stereo focal loss (paper: 10).
        lambda_c: weight of the confidence loss (paper: 80).
        focal_gamma: focal exponent; the paper gives none, the released code uses 50, AcfNet 5 (the
            default of ``conf/model/loss/paper.yaml``, which explains the choice).
        max_focal_weight: cap of the focal weight (>= 1).
        min_sigma: lower bound of the target spread (depth units), keeps the target defined.
        min_sigma_intervals: lower bound of the target spread in units of the pixel's hypothesis
            spacing (0 disables it: the spread is the AUF head's alone).
        min_depth: valid = mask & (gt > min_depth).
        gt_pyramid, regression: see ``MVSLoss`` (the paper says neither how the ground truth is
            downsampled nor anything but "L1"; ``conf/model/loss/paper.yaml`` gives the reasons for the
            defaults, nearest and smooth L1).
    """

    def __init__(
        self,
        level_weights: Sequence[float] | None = (0.5, 1.0, 2.0),
        lambda_sf: float = 10.0,
        lambda_c: float = 80.0,
        focal_gamma: float = 5.0,
        max_focal_weight: float = DEFAULT_MAX_FOCAL_WEIGHT,
        min_sigma: float = 1.0e-3,
        min_sigma_intervals: float = 1.0,
        min_depth: float = 0.0,
        gt_pyramid: str = "nearest",
        regression: str = "smooth_l1",
    ) -> None:
        super().__init__(level_weights, min_depth, gt_pyramid, regression)
        if not max_focal_weight >= 1.0:
            raise ValueError(f"max_focal_weight must be >= 1, got {max_focal_weight}")
        if not min_sigma > 0.0:
            raise ValueError(f"min_sigma must be > 0, got {min_sigma}")
        if not min_sigma_intervals >= 0.0:
            raise ValueError(f"min_sigma_intervals must be >= 0, got {min_sigma_intervals}")
        if not math.isfinite(focal_gamma):
            raise ValueError(f"focal_gamma must be finite, got {focal_gamma}")
        self.lambda_sf = float(lambda_sf)
        self.lambda_c = float(lambda_c)
        self.focal_gamma = float(focal_gamma)
        self.max_focal_weight = float(max_focal_weight)
        self.min_sigma = float(min_sigma)
        self.min_sigma_intervals = float(min_sigma_intervals)

    def target_spread(self, level: LevelOutput, hypotheses: Tensor) -> Tensor:
        """The unimodal target's spread [B,h,w]: the AUF head's, floored (see the class docstring)."""
        sigma = level["auf_sigma"].clamp_min(self.min_sigma)  # type: ignore[typeddict-item]
        if self.min_sigma_intervals > 0 and hypotheses.shape[1] > 1:
            spacing = (hypotheses[:, 1:] - hypotheses[:, :-1]).detach().abs().mean(dim=1)
            sigma = torch.maximum(sigma, self.min_sigma_intervals * spacing)
        return sigma

    def compute(
        self, levels: list[LevelOutput], ground_truth: list[tuple[Tensor, Tensor]]
    ) -> dict[str, Tensor]:
        weights = self.weights_for(len(levels))
        regressions = self.level_regressions(levels, ground_truth)
        terms: dict[str, Tensor] = {}
        regression, focal_sum, conf_sum = [], [], []
        for index, (level, (gt, valid)) in enumerate(zip(levels, ground_truth)):
            sl1 = terms[f"stage{index}_sl1"] = regressions[index]
            regression.append(sl1 * weights[index])
            if not has_auf(level, index):
                continue
            hypotheses = _require(level, index, "hypotheses", "PaperLoss")
            logits = _require(level, index, "logits", "PaperLoss")
            sigma = self.target_spread(level, hypotheses)
            # invalid pixels get a dummy depth so that their (masked-out) target stays finite
            target = unimodal_target(hypotheses, torch.where(valid, gt, 0.0), sigma)
            focal = stereo_focal_loss(
                F.log_softmax(logits, dim=1), target, valid, self.focal_gamma, self.max_focal_weight
            )
            conf = confidence_loss(level["auf_confidence"], valid)  # type: ignore[typeddict-item]
            terms[f"stage{index}_focal"] = focal
            terms[f"stage{index}_confidence"] = conf
            focal_sum.append(focal)
            conf_sum.append(conf)
        total = sum(regression) + self.lambda_sf * sum(focal_sum) + self.lambda_c * sum(conf_sum)
        return {"total": total, **terms}  # type: ignore[dict-item]
