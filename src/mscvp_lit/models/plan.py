"""Per-level plan: which hypothesis strategy, how many hypotheses, which UNet and whether the AUF head
each level uses. Plans are written coarsest level first, as the paper numbers its stages."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from torch import nn

from mscvp_lit.models.components.hypotheses import HypothesisStrategy
from mscvp_lit.models.components.unet import REGULARIZER_ROLES


class LevelPlan(nn.Module):
    """One plan entry: a hypothesis strategy, the role of the regularizer (3D UNet) of the level, and
    whether the network's AUF head (if it has one) filters this level's probabilities."""

    def __init__(self, strategy: HypothesisStrategy, regularizer: str = "refine", auf: bool = False) -> None:
        super().__init__()
        if not isinstance(strategy, HypothesisStrategy):
            raise ValueError(
                f"plan entry strategy must be a HypothesisStrategy, got {type(strategy).__name__}"
            )
        if regularizer not in REGULARIZER_ROLES:
            raise ValueError(
                f"unknown regularizer role {regularizer!r} in plan entry; expected one of {REGULARIZER_ROLES}"
            )
        self.strategy = strategy
        self.regularizer_role = regularizer
        self.carries_auf = bool(auf)

    @property
    def num_hypotheses(self) -> int:
        return self.strategy.num_hypotheses

    def extra_repr(self) -> str:
        return f"regularizer={self.regularizer_role!r}, auf={self.carries_auf}"


def _stage_entries(levels: Mapping[str, Any]) -> list[Any]:
    """The values of ``{"stage1": ..., "stage2": ...}`` (the config's form) in stage order."""
    stages: dict[int, Any] = {}
    for key, entry in levels.items():
        name = str(key)
        number = name.removeprefix("stage")
        if not name.startswith("stage") or not number.isdigit() or int(number) < 1:
            raise ValueError(f"plan levels are named stage1, stage2, ... (coarsest first), got {name!r}")
        stages[int(number)] = entry
    if sorted(stages) != list(range(1, len(stages) + 1)):
        raise ValueError(
            f"plan levels must be stage1..stage{len(stages)} without gaps, got {sorted(map(str, levels))}"
        )
    return [stages[number] for number in sorted(stages)]


class HypothesisPlan(nn.Module):
    """Coarsest-first :class:`LevelPlan` entries; the last entry repeats for extra finer levels.

    ``levels`` is a list, or a mapping ``stage1``, ``stage2``, ... (the config form: ``conf/model/net/plan``
    pulls each stage's strategy from the ``model/net/strategy`` group). At most one entry carries the AUF
    head, at its own stage only (a repeated last entry does not).
    """

    def __init__(
        self, levels: Sequence[LevelPlan | Mapping[str, Any]] | Mapping[str, LevelPlan | Mapping[str, Any]]
    ) -> None:
        super().__init__()
        ordered = _stage_entries(levels) if isinstance(levels, Mapping) else list(levels)
        entries = [entry if isinstance(entry, LevelPlan) else LevelPlan(**dict(entry)) for entry in ordered]
        if not entries:
            raise ValueError("a hypothesis plan needs at least one level")
        auf_stages = [stage for stage, entry in enumerate(entries) if entry.carries_auf]
        if len(auf_stages) > 1:
            raise ValueError(f"plan entries {auf_stages} all set auf: true; at most one level carries AUF")
        self.levels = nn.ModuleList(entries)
        self.auf_stage: int | None = auf_stages[0] if auf_stages else None

    def __len__(self) -> int:
        return len(self.levels)

    def entry(self, stage: int) -> LevelPlan:
        """The entry used at ``stage`` (0 = coarsest level)."""
        return self.levels[min(stage, len(self.levels) - 1)]  # type: ignore[return-value]

    def carries_auf(self, stage: int) -> bool:
        """Whether the AUF head filters ``stage`` (only the entry's own stage, never a repetition)."""
        return self.auf_stage == stage
