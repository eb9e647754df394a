"""The per-level depth regression term, by name.

- ``smooth_l1``: smooth L1 (beta 1) averaged over the valid pixels, what CVP-MVSNet and the released
  MSCVP-MVSNet train with (``--loss_function sl1``, their default); every recipe's default.
- ``l1``: the paper's L1 norm (eq. 8), averaged over the valid pixels like the other terms of eq. 6.
- ``l1_sum``: eq. 8 as printed, a sum over the valid pixels: its size grows with the pixel count
  (about 8e4 x the mean at 320x256), which leaves eq. 6's lambda_SF = 10 and lambda_C = 80 (on per-pixel
  means) without effect and weights the levels by their pixel counts on top of omega.
"""

from __future__ import annotations

from typing import Literal

import torch.nn.functional as F
from torch import Tensor

from mscvp_lit.losses.terms import smooth_l1_masked

Regression = Literal["smooth_l1", "l1", "l1_sum"]
REGRESSIONS: tuple[str, ...] = ("smooth_l1", "l1", "l1_sum")


def check_regression(name: str) -> str:
    """``name`` if it names a regression term, else a ValueError naming the choices."""
    if name not in REGRESSIONS:
        raise ValueError(f"regression must be one of {list(REGRESSIONS)}, got {name!r}")
    return name


def regression_loss(name: str, est: Tensor, gt: Tensor, mask: Tensor) -> Tensor:
    """The ``name`` regression between ``est`` and ``gt`` [B,h,w] over ``mask`` [B,h,w] (bool); 0-d.

    Without a valid pixel every kind is 0 (an empty sum, still in the autograd graph).
    """
    check_regression(name)
    if name == "smooth_l1":
        return smooth_l1_masked(est, gt, mask)
    if est.shape != gt.shape:
        raise ValueError(
            f"depth estimate {tuple(est.shape)} and ground truth {tuple(gt.shape)} differ in shape"
        )
    if mask.shape != est.shape or mask.dtype.is_floating_point:
        raise ValueError(
            f"mask must be bool [B,h,w] = {tuple(est.shape)}, got {mask.dtype} {tuple(mask.shape)}"
        )
    est_valid, gt_valid = est[mask], gt[mask]
    if est_valid.numel() == 0:
        return est_valid.sum()
    return F.l1_loss(est_valid, gt_valid, reduction="sum" if name == "l1_sum" else "mean")
