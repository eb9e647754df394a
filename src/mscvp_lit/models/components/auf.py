"""Adaptive unimodal filtering (AUF) head: per-pixel confidence and unimodal-target spread."""

from __future__ import annotations

import torch
from torch import Tensor, nn


class AUFHead(nn.Module):
    """Confidence f from the regularised logits, and sigma = scale * (alpha_c * (1 - f) + beta_c).

    Conv2d 3x3 D->D//3 (no bias), BN, ReLU, Conv2d 1x1 ->1 (no bias), sigmoid. ``alpha_c`` and
    ``beta_c`` are learned scalars. The defaults are the released code's (initialised to 1, ``scale``
    5, its DTU scale in mm; ``conf/model/net/auf/released.yaml``); the paper's are alpha_c = 13,
    beta_c = 9, scale 1 (``conf/model/net/auf/paper.yaml``, the default model's).
    """

    def __init__(self, in_channels: int, scale: float = 5.0, alpha_init: float = 1.0, beta_init: float = 1.0):
        super().__init__()
        hidden = max(in_channels // 3, 1)
        self.head = nn.Sequential(
            nn.Conv2d(in_channels, hidden, 3, stride=1, padding=1, bias=False),
            nn.BatchNorm2d(hidden),
            nn.ReLU(inplace=True),
            nn.Conv2d(hidden, 1, 1, stride=1, padding=0, bias=False),
        )
        self.alpha_c = nn.Parameter(torch.full((1,), float(alpha_init)))
        self.beta_c = nn.Parameter(torch.full((1,), float(beta_init)))
        self.in_channels = in_channels
        self.scale = scale

    def forward(self, logits: Tensor) -> tuple[Tensor, Tensor]:
        """logits [B, D, h, w] -> (confidence f [B, h, w] in [0, 1], sigma [B, h, w])."""
        if logits.shape[1] != self.in_channels:
            raise ValueError(f"AUF head expects {self.in_channels} hypotheses, got {logits.shape[1]}")
        confidence = torch.sigmoid(self.head(logits)).squeeze(1)
        sigma = (self.alpha_c * (1 - confidence) + self.beta_c) * self.scale
        return confidence, sigma
