"""Loss terms on one pyramid level: regression, unimodal target, stereo focal loss, confidence loss.

Shapes: ``B`` batch, ``D`` hypotheses, ``h x w`` the level's size. Every function returns a 0-d tensor
unless stated otherwise. Two families exist where the released MSCVP-MVSNet code differs from a stable
formulation: ``*_released`` reproduce the released numerics operation by operation (used by ``ReleasedLoss``
and checked against the official fixtures), the others are the numerically safe versions (``PaperLoss``).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor

# the released focal loss adds this to the target so that (1 - p)^-gamma and p * log q never see p = 0
CODE_TARGET_EPS = 1e-40
DEFAULT_MAX_FOCAL_WEIGHT = 1.0e4


def _check_pixels(name: str, tensor: Tensor, mask: Tensor) -> None:
    if tensor.shape[0] != mask.shape[0] or tensor.shape[-2:] != mask.shape[-2:]:
        raise ValueError(
            f"{name} has shape {tuple(tensor.shape)} but the mask has shape {tuple(mask.shape)}: "
            "batch and spatial sizes must agree"
        )
    if mask.dtype != torch.bool:
        raise ValueError(f"mask must be a bool tensor, got {mask.dtype}")


def masked_mean(values: Tensor, mask: Tensor) -> Tensor:
    """Mean of ``values`` [B,h,w] over the pixels where ``mask`` [B,h,w] is True.

    Without any valid pixel the result is 0 (an empty sum, still part of the autograd graph) rather
    than the NaN of an empty mean, so that a sample without ground truth does not poison a batch.
    """
    _check_pixels("values", values, mask)
    selected = values[mask]
    if selected.numel() == 0:
        return selected.sum()
    return selected.mean()


def smooth_l1_masked(est: Tensor, gt: Tensor, mask: Tensor) -> Tensor:
    """Smooth L1 (beta 1) between ``est`` and ``gt`` [B,h,w], averaged over the valid pixels.

    Same numerics as ``F.smooth_l1_loss(est[mask], gt[mask])`` (CVP-MVSNet and MSCVP-MVSNet); 0 when
    ``mask`` [B,h,w] bool has no True entry.
    """
    if est.shape != gt.shape:
        raise ValueError(
            f"depth estimate {tuple(est.shape)} and ground truth {tuple(gt.shape)} differ in shape"
        )
    _check_pixels("depth estimate", est, mask)
    est_valid, gt_valid = est[mask], gt[mask]
    if est_valid.numel() == 0:
        return est_valid.sum()
    return F.smooth_l1_loss(est_valid, gt_valid, reduction="mean", beta=1.0)


def unimodal_target(hypotheses: Tensor, depth_gt: Tensor, sigma: Tensor) -> Tensor:
    """Laplacian-shaped reference distribution over the hypotheses (AcfNet / MSCVP eq. 3).

    Args:
        hypotheses: [B,D,h,w] depth of every hypothesis.
        depth_gt:   [B,h,w] ground-truth depth.
        sigma:      [B,h,w] spread (> 0), in depth units.

    Returns:
        [B,D,h,w] ``softmax_d(-|h_d - d_gt| / sigma)``; sums to 1 over D and peaks at the hypothesis
        nearest to the ground truth.
    """
    if hypotheses.dim() != 4:
        raise ValueError(f"hypotheses must be [B,D,h,w], got shape {tuple(hypotheses.shape)}")
    for name, tensor in (("depth_gt", depth_gt), ("sigma", sigma)):
        if tensor.shape != hypotheses.shape[:1] + hypotheses.shape[2:]:
            raise ValueError(
                f"{name} must be [B,h,w] = {tuple(hypotheses.shape[:1] + hypotheses.shape[2:])} to match "
                f"the hypotheses, got {tuple(tensor.shape)}"
            )
    # same operation order as the released code: negate the distance, then divide by the spread
    scaled_distance = (-(hypotheses - depth_gt.unsqueeze(1)).abs()) / sigma.unsqueeze(1)
    return torch.softmax(scaled_distance, dim=1)


def stereo_focal_loss_released(prob: Tensor, target: Tensor, mask: Tensor, gamma: float) -> Tensor:
    """The released MSCVP-MVSNet stereo focal loss, with its numerics.

    Args:
        prob:   [B,D,h,w] the network's softmax PROBABILITIES; the released code applies
                ``log_softmax`` to them again (a double softmax), and so does this function.
        target: [B,D,h,w] unimodal target (``unimodal_target``).
        mask:   [B,h,w] bool, valid ground truth.
        gamma:  focal exponent (50 in the released training script).

    Returns:
        ``mean_pixels(-sum_d p~ * log_softmax(prob) * (1 - p~)^-gamma * mask)`` with
        ``p~ = target * mask + 1e-40``; the mean runs over ALL pixels (invalid ones contribute 0).
        ``(1 - p~)^-gamma`` overflows float32 (to inf) once p~ > 1 - 3.4e38^(-1/gamma), i.e. 0.83
        at gamma 50, which makes the loss inf: that is the released behaviour, kept on purpose.
    """
    if prob.shape != target.shape:
        raise ValueError(f"prob {tuple(prob.shape)} and target {tuple(target.shape)} differ in shape")
    _check_pixels("prob", prob, mask)
    valid = mask.unsqueeze(1)
    target = target * valid + CODE_TARGET_EPS
    log_est = F.log_softmax(prob, dim=1)
    weight = (1.0 - target).pow(-gamma)
    return -((target * log_est) * weight * valid.float()).sum(dim=1, keepdim=True).mean()


def focal_weight(target: Tensor, gamma: float, max_weight: float = DEFAULT_MAX_FOCAL_WEIGHT) -> Tensor:
    """Stereo focal weight ``(1 - target)^-gamma`` [B,D,h,w], computed in log space and clamped.

    ``log w = -gamma * log1p(-target)``, with ``target`` first clamped to at most ``1 - eps(dtype)`` so
    that the logarithm stays finite (and ``gamma = 0`` gives exactly 1, never ``0 * inf``); ``log w`` is
    then clamped at ``log(max_weight)`` (and at most ``log(finfo.max) - 1``) before ``exp``. The result
    equals the exact weight wherever that is <= the cap, is the cap elsewhere (no gradient there), and is
    finite for any gamma that is finite in the target's dtype (a negative gamma gives weights <= 1).
    """
    if not max_weight >= 1.0:
        raise ValueError(f"max_weight must be >= 1 (a weight cap), got {max_weight}")
    finfo = torch.finfo(target.dtype)
    if not abs(gamma) <= finfo.max:
        raise ValueError(f"focal gamma must be finite in {target.dtype}, got {gamma}")
    log_weight = (-gamma) * torch.log1p(-target.clamp(max=1.0 - finfo.eps))
    # one e-fold below the dtype's largest value, so that exp cannot round up to inf
    log_cap = min(math.log(max_weight), math.log(finfo.max) - 1.0)
    return torch.exp(log_weight.clamp(max=log_cap))


def stereo_focal_loss(
    log_prob: Tensor,
    target: Tensor,
    mask: Tensor,
    gamma: float,
    max_weight: float = DEFAULT_MAX_FOCAL_WEIGHT,
) -> Tensor:
    """Stable stereo focal loss (MSCVP eq. 5), mean over the valid pixels.

    Args:
        log_prob:   [B,D,h,w] log-probabilities of the estimate, i.e. ``log_softmax`` of the LOGITS.
        target:     [B,D,h,w] unimodal target.
        mask:       [B,h,w] bool, valid ground truth.
        gamma:      focal exponent; 0 gives the cross-entropy ``-sum_d target * log_prob``.
        max_weight: cap of the focal weight, see ``focal_weight``.
    """
    if log_prob.shape != target.shape:
        raise ValueError(f"log_prob {tuple(log_prob.shape)} and target {tuple(target.shape)} differ in shape")
    _check_pixels("log_prob", log_prob, mask)
    weight = focal_weight(target, gamma, max_weight)
    per_pixel = -(weight * target * log_prob).sum(dim=1)
    return masked_mean(per_pixel, mask)


def confidence_loss_released(auf_confidence: Tensor) -> Tensor:
    """The released confidence loss ``mean(-logsigmoid(f))`` over ALL pixels.

    ``auf_confidence`` [B,h,w] (or [B,1,h,w]) is already a sigmoid output, so this is a double
    sigmoid: it is bounded in [log 2 - log(1 + e^-1), log 2] = [0.31, 0.69] and never reaches 0.
    """
    return (-F.logsigmoid(auf_confidence)).mean()


def confidence_loss(auf_confidence: Tensor, mask: Tensor | None = None) -> Tensor:
    """Confidence loss ``mean(-log f)`` (MSCVP eq. 7) over the valid pixels (all pixels when mask is None).

    ``f`` [B,h,w] is clamped at the smallest normal float of its dtype, so the term stays finite
    (at most 87.3 in float32) when the sigmoid underflows to 0.
    """
    nll = -torch.log(auf_confidence.clamp_min(torch.finfo(auf_confidence.dtype).tiny))
    if mask is None:
        return nll.mean()
    return masked_mean(nll, mask)
