"""Depth-map metrics as torchmetrics objects, reduced correctly across batches and processes.

All metrics are pixel-weighted over the valid pixels of every sample seen: MAE and RMSE in scene units
(DTU: mm), mean absolute relative error, and the share of valid pixels whose error is below each
threshold (``thres2mm`` ... on DTU).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torchmetrics import Metric


def threshold_name(threshold: float, unit: str = "mm") -> str:
    """Metric key of the within-``threshold`` share, e.g. ``thres2mm``."""
    return f"thres{threshold:g}{unit}"


class DepthMetrics(Metric):
    """Accumulates depth errors over valid pixels.

    ``update(pred [B,H,W], target [B,H,W], mask [B,H,W] bool)``; ``compute()`` returns a dict
    ``{"mae", "rmse", "abs_rel", "thres<t><unit>" ...}``. Empty accumulations give NaN, not zero.
    """

    full_state_update = False
    higher_is_better = False
    abs_sum: Tensor
    sq_sum: Tensor
    rel_sum: Tensor
    count: Tensor
    within: Tensor

    def __init__(self, thresholds: Sequence[float] = (2.0, 4.0, 8.0), unit: str = "mm") -> None:
        super().__init__()
        self.thresholds = tuple(float(t) for t in thresholds)
        self.unit = unit
        zero = torch.tensor(0.0, dtype=torch.float64)
        self.add_state("abs_sum", default=zero.clone(), dist_reduce_fx="sum")
        self.add_state("sq_sum", default=zero.clone(), dist_reduce_fx="sum")
        self.add_state("rel_sum", default=zero.clone(), dist_reduce_fx="sum")
        self.add_state("count", default=zero.clone(), dist_reduce_fx="sum")
        self.add_state(
            "within", default=torch.zeros(len(self.thresholds), dtype=torch.float64), dist_reduce_fx="sum"
        )

    def update(self, pred: Tensor, target: Tensor, mask: Tensor) -> None:
        if pred.shape != target.shape or mask.shape != target.shape:
            raise ValueError(
                f"DepthMetrics: shapes differ: pred {tuple(pred.shape)}, target {tuple(target.shape)}, "
                f"mask {tuple(mask.shape)}"
            )
        # a NaN / inf prediction is not scored (the test export counts such views, test/nonfinite_views)
        valid = mask.bool() & torch.isfinite(target) & (target > 0) & torch.isfinite(pred)
        err = (pred.detach().double() - target.double())[valid]
        gt = target.double()[valid]
        abs_err = err.abs()
        self.abs_sum += abs_err.sum()
        self.sq_sum += (err * err).sum()
        self.rel_sum += (abs_err / gt).sum()
        self.count += float(err.numel())
        thr = torch.tensor(self.thresholds, dtype=torch.float64, device=err.device)
        self.within += (abs_err[:, None] < thr[None, :]).sum(0).double()

    def compute(self) -> dict[str, Tensor]:
        n = self.count
        nan = torch.tensor(float("nan"), dtype=torch.float64, device=n.device)
        out = {
            "mae": self.abs_sum / n if n > 0 else nan,
            "rmse": torch.sqrt(self.sq_sum / n) if n > 0 else nan,
            "abs_rel": self.rel_sum / n if n > 0 else nan,
        }
        for i, t in enumerate(self.thresholds):
            out[threshold_name(t, self.unit)] = self.within[i] / n if n > 0 else nan
        return out


def resize_depth_nearest(depth: Tensor, mask: Tensor, size: tuple[int, int]) -> tuple[Tensor, Tensor]:
    """Nearest-neighbour resize of ground truth ``depth`` [B,H,W] and ``mask`` [B,H,W] to ``size`` (h, w).

    For exact halving this picks ``depth[:, ::2**i, ::2**i]``, the official per-level ground truth.
    """
    if tuple(depth.shape[-2:]) == tuple(size):
        return depth, mask
    d = F.interpolate(depth[:, None].float(), size=size, mode="nearest")[:, 0]
    m = F.interpolate(mask[:, None].float(), size=size, mode="nearest")[:, 0] > 0.5
    return d, m


class PyramidDepthMetrics(nn.Module):
    """Final-level and per-level :class:`DepthMetrics` for one split.

    Keys: ``<split>/<metric>`` for the final depth and ``<split>/stage<i>/<metric>`` per level
    (stage 0 coarsest, as in the network output). Levels are created lazily, so any number of levels can be evaluated.
    """

    def __init__(self, split: str, thresholds: Sequence[float] = (2.0, 4.0, 8.0), unit: str = "mm") -> None:
        super().__init__()
        self.split = split
        self.thresholds = tuple(thresholds)
        self.unit = unit
        self.final = DepthMetrics(self.thresholds, unit)
        self.levels = nn.ModuleList()

    def update(self, final_depth: Tensor, level_depths: Sequence[Tensor], gt: Tensor, mask: Tensor) -> None:
        """``final_depth`` [B,H,W]; ``level_depths`` coarsest first, each [B,h,w]; ``gt``/``mask`` [B,H,W]."""
        self.final.update(final_depth, gt, mask)
        while len(self.levels) < len(level_depths):
            self.levels.append(DepthMetrics(self.thresholds, self.unit).to(gt.device))
        for metric, depth in zip(self.level_metrics, level_depths):
            gt_l, mask_l = resize_depth_nearest(gt, mask, (int(depth.shape[-2]), int(depth.shape[-1])))
            metric.update(depth, gt_l, mask_l)

    def compute(self) -> dict[str, float]:
        out = {f"{self.split}/{k}": float(v) for k, v in self.final.compute().items()}
        for i, metric in enumerate(self.level_metrics):
            if metric.update_count == 0:
                continue
            out.update({f"{self.split}/stage{i}/{k}": float(v) for k, v in metric.compute().items()})
        return out

    def reset(self) -> None:
        self.final.reset()
        for metric in self.level_metrics:
            metric.reset()

    @property
    def level_metrics(self) -> list[DepthMetrics]:
        return [cast(DepthMetrics, m) for m in self.levels]
