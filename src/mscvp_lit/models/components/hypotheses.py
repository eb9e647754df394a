"""Depth hypothesis strategies (DHS1 uniform, DHS2 variance-based, DHS3 epipolar), one module per level.

Every strategy maps a :class:`LevelContext` to hypotheses [B, D, h, w] (per-pixel) or [B, D, 1, 1]
(fronto-parallel planes, broadcast over the image).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from mscvp_lit.geometry.epipolar import EpipolarSolver, IntervalStatistic, epipolar_depth_interval
from mscvp_lit.types import LevelOutput


@dataclass
class LevelContext:
    """What a strategy may use to place the hypotheses of one pyramid level.

    stage: 0 for the coarsest level, 1 for the next finer one, ...
    size: (h, w) of this level.
    depth_min, depth_max: [B] float64 per-sample depth range.
    previous: the coarser level's output (None at the coarsest level).
    ref_intrinsics [B, 3, 3], ref_extrinsics [B, 4, 4], src_intrinsics [B, S, 3, 3], src_extrinsics [B, S, 4, 4]:
        cameras at this level's resolution.
    """

    stage: int
    size: tuple[int, int]
    depth_min: Tensor
    depth_max: Tensor
    previous: LevelOutput | None
    ref_intrinsics: Tensor
    ref_extrinsics: Tensor
    src_intrinsics: Tensor
    src_extrinsics: Tensor


def upsample_map(values: Tensor, size: tuple[int, int]) -> Tensor:
    """Bicubic (align_corners False) resize of [B, h, w] maps to ``size``; gradients flow."""
    return F.interpolate(values.unsqueeze(0), size=size, mode="bicubic", align_corners=False).squeeze(0)


def _require_previous(ctx: LevelContext, name: str) -> LevelOutput:
    if ctx.previous is None:
        raise ValueError(f"{name} refines a coarser estimate and cannot be used at the coarsest level")
    return ctx.previous


def _check_count(num_hypotheses: int) -> None:
    if num_hypotheses < 2:
        raise ValueError(f"num_hypotheses must be >= 2, got {num_hypotheses}")


class HypothesisStrategy(nn.Module):
    """Base class: ``name`` is reported in ``LevelOutput["strategy"]``."""

    name = "base"

    def __init__(self, num_hypotheses: int) -> None:
        super().__init__()
        _check_count(num_hypotheses)
        self.num_hypotheses = num_hypotheses


class UniformFullRange(HypothesisStrategy):
    """DHS1 plane sweep: D planes evenly spaced over [depth_min, depth_max], both ends included.

    Plane k is ``depth_min + k * (depth_max - depth_min) / (D - 1)`` computed in float64 and stored in
    float32, which is what the official ``torch.range`` call produces for float64 ranges.
    """

    name = "dhs1"

    def forward(self, ctx: LevelContext) -> Tensor:
        dmin, dmax = ctx.depth_min.double(), ctx.depth_max.double()
        step = (dmax - dmin) / (self.num_hypotheses - 1)
        k = torch.arange(self.num_hypotheses, dtype=torch.float64, device=dmin.device)
        planes = dmin.unsqueeze(1) + k.unsqueeze(0) * step.unsqueeze(1)
        return planes.float().view(*planes.shape, 1, 1)


def _uniform_band(low: Tensor, high: Tensor, num: int) -> Tensor:
    """[B, h, w] bounds -> [B, num, h, w] evenly spaced, both ends included."""
    interval = (high - low).unsqueeze(1) / (num - 1)
    k = torch.arange(num, device=low.device).view(1, num, 1, 1)
    return low.unsqueeze(1) + interval * k


class UniformAroundDepth(HypothesisStrategy):
    """DHS1 as a refinement: D samples over a hand-set range centred on the upsampled depth.

    ``ranges`` holds the full range width per refinement stage (stage 1 = the level after the coarsest;
    the last entry repeats). The band is shifted to stay inside [depth_min, depth_max].
    """

    name = "dhs1"

    def __init__(self, num_hypotheses: int, ranges: list[float] | tuple[float, ...]) -> None:
        super().__init__(num_hypotheses)
        ranges = [float(r) for r in ranges]
        if not ranges or min(ranges) <= 0:
            raise ValueError(f"ranges must be a non-empty list of positive widths, got {ranges}")
        self.ranges = ranges

    def forward(self, ctx: LevelContext) -> Tensor:
        previous = _require_previous(ctx, "UniformAroundDepth")
        width = self.ranges[min(ctx.stage - 1, len(self.ranges) - 1)]
        depth_up = upsample_map(previous["depth"], ctx.size)
        dmin = ctx.depth_min.to(depth_up.dtype).view(-1, 1, 1)
        dmax = ctx.depth_max.to(depth_up.dtype).view(-1, 1, 1)
        span = torch.minimum(torch.full_like(dmax, width), dmax - dmin)
        low = torch.maximum(torch.minimum(depth_up - span / 2, dmax - span), dmin)
        return _uniform_band(low, low + span, self.num_hypotheses)


class VarianceBasedRange(HypothesisStrategy):
    """DHS2: a per-pixel band from the coarser level's probability spread.

    ``std = lam * sqrt(sum_d P_d (h_d - d_hat)^2)``; depth and std are upsampled bicubically; the band is
    ``d_up -/+ ((gamma + 1) * std_up + beta)`` with learned scalars gamma, beta (init 0), sampled with D
    evenly spaced values. ``keep_valid`` (default) uses a positive half-width (at least ``min_half_width``)
    and keeps the band inside [depth_min, depth_max]; ``keep_valid=False`` reproduces the released code,
    whose band may leave the depth range or invert.
    """

    name = "dhs2"

    def __init__(
        self,
        num_hypotheses: int = 32,
        lam: float = 1.5,
        keep_valid: bool = True,
        min_half_width: float = 1e-3,
        gamma_init: float = 0.0,
        beta_init: float = 0.0,
    ) -> None:
        super().__init__(num_hypotheses)
        self.lam = lam
        self.keep_valid = keep_valid
        self.min_half_width = min_half_width
        self.gamma = nn.Parameter(torch.full((1,), float(gamma_init)))
        self.beta = nn.Parameter(torch.full((1,), float(beta_init)))

    def spread(self, previous: LevelOutput) -> Tensor:
        """lam * standard deviation of the coarser level's distribution, [B, h', w']."""
        hyps, prob, depth = previous["hypotheses"], previous["prob"], previous["depth"]
        variance = torch.sum((hyps - depth.unsqueeze(1)) ** 2 * prob, dim=1)
        if self.keep_valid:
            variance = variance.clamp_min(1e-12)
            return self.lam * variance**0.5
        # the released arithmetic where the variance is positive; 0 (a one-hot distribution) has an
        # infinite square-root gradient, so such a pixel gets spread 0 with gradient 0 instead
        positive = variance > 0
        root = torch.where(positive, variance, torch.ones_like(variance)) ** 0.5
        return self.lam * torch.where(positive, root, torch.zeros_like(root))

    def bounds(self, ctx: LevelContext) -> tuple[Tensor, Tensor]:
        """(low, high) [B, h, w] of the band."""
        previous = _require_previous(ctx, "VarianceBasedRange")
        depth_up = upsample_map(previous["depth"], ctx.size)
        std_up = upsample_map(self.spread(previous), ctx.size)
        if not self.keep_valid:
            low = depth_up - (self.gamma + 1) * std_up - self.beta
            high = depth_up + (self.gamma + 1) * std_up + self.beta
            return low, high
        dmin = ctx.depth_min.to(depth_up.dtype).view(-1, 1, 1)
        dmax = ctx.depth_max.to(depth_up.dtype).view(-1, 1, 1)
        half = ((self.gamma + 1) * std_up + self.beta).abs().clamp_min(self.min_half_width)
        centre = torch.minimum(torch.maximum(depth_up, dmin), dmax)
        low = torch.maximum(centre - half, dmin)
        high = torch.minimum(centre + half, dmax)
        return low, high

    def forward(self, ctx: LevelContext) -> Tensor:
        low, high = self.bounds(ctx)
        return _uniform_band(low, high, self.num_hypotheses)


class EpipolarHypotheses(HypothesisStrategy):
    """DHS3 (CVP-MVSNet): ``d_up + k * delta`` for k = -D/2 .. D/2 - 1.

    delta is the depth change that moves the projection in the FIRST source view by ``pixel_interval``
    pixels along the epipolar line (float64, one value per image). While training, ``train_interval``
    replaces it when set (the released code hard-codes 6.8085 mm on DTU); ``test_interval`` does the
    same in evaluation mode.

    Two behaviours, chosen by ``interval_statistic`` and ``keep_valid`` (both default from ``solver``):

    - default (``solver="least_squares"``): delta is the MEDIAN of the per-pixel intervals over the
      well-conditioned pixels (reference ray at least ``min_baseline_angle`` degrees from the baseline,
      point in front of the source camera), so an epipole inside the image (forward camera motion) does
      not blow it up; and the band stays valid: its centre is clamped to [depth_min, depth_max], it is
      shifted to lie inside that range and, if 8 intervals are wider than the range, its spacing shrinks
      to fit, so every hypothesis is a positive depth inside the range. An image without any
      well-conditioned pixel (no baseline) falls back to the range divided by D - 1.
    - faithful (``solver="official"``): the mean over ALL pixels and an unclamped band, as released
      (bit for bit).
    """

    name = "dhs3"

    def __init__(
        self,
        num_hypotheses: int = 8,
        pixel_interval: float = 1.0,
        train_interval: float | None = None,
        test_interval: float | None = None,
        solver: EpipolarSolver = "least_squares",
        interval_statistic: IntervalStatistic | None = None,
        keep_valid: bool | None = None,
        min_baseline_angle: float = 5.0,
    ) -> None:
        super().__init__(num_hypotheses)
        if solver not in ("least_squares", "official"):
            raise ValueError(f"unknown epipolar solver {solver!r}; expected 'least_squares' or 'official'")
        faithful = solver == "official"
        if interval_statistic is None:
            interval_statistic = "mean" if faithful else "median"
        if interval_statistic not in ("mean", "median"):
            raise ValueError(
                f"unknown interval statistic {interval_statistic!r}; expected 'mean' or 'median'"
            )
        if not pixel_interval > 0.0:
            raise ValueError(
                f"pixel_interval (epipolar_pixel_interval) must be > 0 source pixels, got {pixel_interval}"
            )
        if not 0.0 <= min_baseline_angle < 90.0:
            raise ValueError(f"min_baseline_angle must be in [0, 90) degrees, got {min_baseline_angle}")
        self.pixel_interval = pixel_interval
        self.train_interval = train_interval
        self.test_interval = test_interval
        self.solver: EpipolarSolver = solver
        self.interval_statistic: IntervalStatistic = interval_statistic
        self.keep_valid = (not faithful) if keep_valid is None else bool(keep_valid)
        self.min_baseline_angle = float(min_baseline_angle)

    def offsets(self, device: torch.device) -> Tensor:
        """The integer multipliers k, [D]."""
        half = self.num_hypotheses // 2
        return torch.arange(-half, self.num_hypotheses - half, device=device)

    def interval(self, ctx: LevelContext, depth_up: Tensor) -> Tensor:
        """Geometric delta [B] float64 from the first source view (NaN: no well-conditioned pixel)."""
        return epipolar_depth_interval(
            depth_up.detach(),
            ctx.ref_intrinsics,
            ctx.ref_extrinsics,
            ctx.src_intrinsics[:, 0],
            ctx.src_extrinsics[:, 0],
            pixel_interval=self.pixel_interval,
            solver=self.solver,
            statistic=self.interval_statistic,
            min_baseline_angle=self.min_baseline_angle,
        )

    def forward(self, ctx: LevelContext) -> Tensor:
        previous = _require_previous(ctx, "EpipolarHypotheses")
        depth_up = upsample_map(previous["depth"], ctx.size)
        if self.keep_valid:
            return self._valid_band(ctx, depth_up)
        k = self.offsets(depth_up.device)
        fixed = self.train_interval if self.training else self.test_interval
        if fixed is not None:
            steps = k.to(depth_up.dtype) * torch.tensor(fixed, dtype=depth_up.dtype, device=depth_up.device)
            return depth_up.unsqueeze(1) + steps.view(1, -1, 1, 1)
        delta = self.interval(ctx, depth_up)  # [B] float64
        # no baseline or a source behind the camera: no geometric interval; the range over D - 1 instead
        fallback = (ctx.depth_max.double() - ctx.depth_min.double()) / (self.num_hypotheses - 1)
        delta = torch.where(torch.isfinite(delta) & (delta > 0), delta, fallback)
        steps = k.double().view(1, -1, 1, 1) * delta.view(-1, 1, 1, 1)
        # computed in float64 and stored in float32, as the official code does
        exact = (depth_up.detach().double().unsqueeze(1) + steps).float()
        if not (torch.is_grad_enabled() and depth_up.requires_grad):
            return exact
        # same values (to float32 rounding) with gradients reaching depth_up
        return depth_up.unsqueeze(1) + (exact - depth_up.detach().unsqueeze(1))

    def _valid_band(self, ctx: LevelContext, depth_up: Tensor) -> Tensor:
        """[B, D, h, w]: D evenly spaced hypotheses inside [depth_min, depth_max] around depth_up."""
        dtype = depth_up.dtype
        dmin = ctx.depth_min.double().clamp_min(torch.finfo(dtype).tiny)
        dmax = torch.maximum(ctx.depth_max.double(), dmin)
        gaps = self.num_hypotheses - 1
        fixed = self.train_interval if self.training else self.test_interval
        if fixed is not None:
            delta = torch.full_like(dmin, float(fixed))
        else:
            centre = torch.minimum(
                torch.maximum(depth_up.detach().double(), dmin.view(-1, 1, 1)), dmax.view(-1, 1, 1)
            )
            delta = self.interval(ctx, centre)
            delta = torch.where(torch.isfinite(delta) & (delta > 0), delta, (dmax - dmin) / gaps)
        spacing = torch.minimum(delta, (dmax - dmin) / gaps)  # [B], the band fits inside the range
        span = spacing * gaps
        below = self.num_hypotheses // 2
        # depth_up - below * spacing, moved into [dmin, dmax - span]; gradients reach depth_up inside
        view = (-1, 1, 1)
        low = depth_up - (below * spacing).to(dtype).view(view)
        low = torch.minimum(torch.maximum(low, dmin.to(dtype).view(view)), (dmax - span).to(dtype).view(view))
        k = torch.arange(self.num_hypotheses, device=depth_up.device, dtype=dtype).view(1, -1, 1, 1)
        return low.unsqueeze(1) + k * spacing.to(dtype).view(-1, 1, 1, 1)
