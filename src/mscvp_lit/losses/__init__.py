"""Training losses: the recipes (``CVPLoss``, ``ReleasedLoss``, ``PaperLoss``, ``ScaleFreeLoss``) and
their terms."""

from mscvp_lit.losses.levels import downsample_gt, resolve_level_weights
from mscvp_lit.losses.recipes import CVPLoss, MVSLoss, NonFiniteLossWarning, PaperLoss, ReleasedLoss
from mscvp_lit.losses.scale_free import ScaleFreeLoss
from mscvp_lit.losses.terms import (
    confidence_loss,
    confidence_loss_released,
    focal_weight,
    masked_mean,
    smooth_l1_masked,
    stereo_focal_loss,
    stereo_focal_loss_released,
    unimodal_target,
)

__all__ = [
    "CVPLoss",
    "MVSLoss",
    "NonFiniteLossWarning",
    "PaperLoss",
    "ReleasedLoss",
    "ScaleFreeLoss",
    "confidence_loss",
    "confidence_loss_released",
    "downsample_gt",
    "focal_weight",
    "masked_mean",
    "resolve_level_weights",
    "smooth_l1_masked",
    "stereo_focal_loss",
    "stereo_focal_loss_released",
    "unimodal_target",
]
