"""Training losses: the recipes (``CVPLoss``, ``CodeLoss``, ``PaperLoss``) and their terms."""

from mscvp_lit.losses.levels import downsample_gt, resolve_level_weights
from mscvp_lit.losses.recipes import CodeLoss, CVPLoss, MVSLoss, NonFiniteLossWarning, PaperLoss
from mscvp_lit.losses.terms import (
    confidence_loss,
    confidence_loss_code,
    focal_weight,
    masked_mean,
    smooth_l1_masked,
    stereo_focal_loss,
    stereo_focal_loss_code,
    unimodal_target,
)

__all__ = [
    "CVPLoss",
    "CodeLoss",
    "MVSLoss",
    "NonFiniteLossWarning",
    "PaperLoss",
    "confidence_loss",
    "confidence_loss_code",
    "downsample_gt",
    "focal_weight",
    "masked_mean",
    "resolve_level_weights",
    "smooth_l1_masked",
    "stereo_focal_loss",
    "stereo_focal_loss_code",
    "unimodal_target",
]
