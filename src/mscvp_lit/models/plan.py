"""Per-level plan: which hypothesis strategy, how many hypotheses and which UNet each level uses."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from torch import nn

from mscvp_lit.models.components.hypotheses import HypothesisStrategy
from mscvp_lit.models.components.unet import UNET_ROLES


class LevelPlan(nn.Module):
    """One plan entry: a hypothesis strategy and the role of the UNet that regularises the level."""

    def __init__(self, strategy: HypothesisStrategy, unet: str = "refine") -> None:
        super().__init__()
        if not isinstance(strategy, HypothesisStrategy):
            raise ValueError(
                f"plan entry strategy must be a HypothesisStrategy, got {type(strategy).__name__}"
            )
        if unet not in UNET_ROLES:
            raise ValueError(f"unknown UNet role {unet!r} in plan entry; expected one of {UNET_ROLES}")
        self.strategy = strategy
        self.unet_role = unet

    @property
    def num_hypotheses(self) -> int:
        return self.strategy.num_hypotheses

    def extra_repr(self) -> str:
        return f"unet={self.unet_role!r}"


class HypothesisPlan(nn.Module):
    """Coarsest-first list of :class:`LevelPlan`; the last entry repeats for extra finer levels."""

    def __init__(self, levels: Sequence[LevelPlan | Mapping[str, Any]]) -> None:
        super().__init__()
        entries = [entry if isinstance(entry, LevelPlan) else LevelPlan(**dict(entry)) for entry in levels]
        if not entries:
            raise ValueError("a hypothesis plan needs at least one level")
        self.levels = nn.ModuleList(entries)

    def __len__(self) -> int:
        return len(self.levels)

    def entry(self, stage: int) -> LevelPlan:
        """The entry used at ``stage`` (0 = coarsest level)."""
        return self.levels[min(stage, len(self.levels) - 1)]  # type: ignore[return-value]
