"""Photometric confidence of a depth estimate (MVSNet / CVP-MVSNet)."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor


@torch.no_grad()
def photometric_confidence(prob: Tensor) -> Tensor:
    """Probability mass of the 4 hypotheses around the expected index.

    ``s_i = sum_{j = i-1}^{i+2} p_j``, ``i* = floor(sum_d p_d * d)``, confidence ``s_{i*}``.

    Args:
        prob: [B, D, h, w] probabilities over hypotheses.
    Returns:
        [B, h, w] confidence in [0, 1] (no gradient).
    """
    num_depth = prob.shape[1]
    window = 4 * F.avg_pool3d(F.pad(prob.unsqueeze(1), (0, 0, 0, 0, 1, 2)), (4, 1, 1), stride=1).squeeze(1)
    index = torch.arange(num_depth, dtype=prob.dtype, device=prob.device).view(1, -1, 1, 1)
    expected = (prob * index).sum(1).long().clamp_(0, num_depth - 1)
    return torch.gather(window, 1, expected.unsqueeze(1)).squeeze(1)
