"""Cost volumes that aggregate the reference features with the warped source features."""

from __future__ import annotations

from torch import Tensor, nn


class CostVolume(nn.Module):
    """Aggregates ref [B, C, r, w] and warped sources [B, S, C, D, r, w] into [B, C', D, r, w].

    ``row_local``: every output row depends only on the same input row (per-pixel aggregation), so
    inference may compute the volume in bands of rows (:class:`~mscvp_lit.models.execution.Executor`).
    A cost volume that mixes rows (e.g. a learned 2-D aggregation) must set it to False.
    """

    row_local: bool = True

    def output_channels(self, feature_channels: int) -> int:
        raise NotImplementedError


class VarianceCost(CostVolume):
    """Feature variance across the reference and all source views (CVP-MVSNet), C channels out.

    ``ref_squared=False`` (default) is the true variance ``mean(f^2) - mean(f)^2``. ``ref_squared=True``
    reproduces the official in-place quirk in which the reference enters both sums as r^2:
    ``(r^2 + sum w^2) / (N+1) - ((r^2 + sum w) / (N+1))^2``.
    """

    def __init__(self, ref_squared: bool = False) -> None:
        super().__init__()
        self.ref_squared = ref_squared

    def output_channels(self, feature_channels: int) -> int:
        return feature_channels

    def forward(self, ref_feature: Tensor, warped: Tensor) -> Tensor:
        """ref_feature [B, C, r, w], warped [B, S, C, D, r, w] -> cost [B, C, D, r, w]."""
        ref = ref_feature.unsqueeze(2)
        ref_sq = ref.square()
        total = ref_sq if self.ref_squared else ref
        total_sq = ref_sq
        for view in range(warped.shape[1]):
            src = warped[:, view]
            total = total + src
            total_sq = total_sq + src.square()
        count = warped.shape[1] + 1
        return (total_sq / count).sub_((total / count).square())


class GroupCorrelationCost(CostVolume):
    """Group-wise correlation (GwcNet), averaged over the source views; the reference is not a term.

    ``c_g = (1/N) * sum_i mean_{c in g}(r_c * w_{i,c})`` for G groups of C/G channels.
    """

    def __init__(self, groups: int = 4) -> None:
        super().__init__()
        if groups < 1:
            raise ValueError(f"groups must be >= 1, got {groups}")
        self.groups = groups

    def output_channels(self, feature_channels: int) -> int:
        if feature_channels % self.groups:
            raise ValueError(f"{feature_channels} feature channels do not split into {self.groups} groups")
        return self.groups

    def forward(self, ref_feature: Tensor, warped: Tensor) -> Tensor:
        """ref_feature [B, C, r, w], warped [B, S, C, D, r, w] -> cost [B, G, D, r, w]."""
        batch, views, channels, num_depth, rows, width = warped.shape
        if channels % self.groups:
            raise ValueError(f"{channels} feature channels do not split into {self.groups} groups")
        total = warped[:, 0]
        for view in range(1, views):
            total = total + warped[:, view]
        shape = (batch, self.groups, channels // self.groups, num_depth, rows, width)
        ref = ref_feature.unsqueeze(2).view(batch, self.groups, channels // self.groups, 1, rows, width)
        return (total.view(shape) * ref).mean(2).div_(views)
