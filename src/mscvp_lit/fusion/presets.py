"""Named fusion threshold sets.

- ``cvp``: the CVP-MVSNet python filter (confidence > 0.9, 0.5 px, 1 % relative depth, >= 3 sources).
- ``mvsnet``: MVSNet-pytorch / CasMVSNet (confidence > 0.8, 1 px, 1 %, >= 3 sources).
- ``dynamic``: the dynamic consistency check of D2HC-RMVSNet (Yan et al., "Dense Hybrid Recurrent
  Multi-view Stereo Net with Dynamic Consistency Checking", ECCV 2020), in the form used by later
  open-source MVS fusion scripts: a pixel is kept when, for some n in 2..10, at least n sources agree
  within n/4 px reprojection error and n/1300 relative depth difference (more agreeing views allow looser
  per-view thresholds), here with confidence > 0.8 (the MVSNet-pytorch value).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class FusionThresholds:
    """Keyword arguments of :func:`mscvp_lit.fusion.fuse` (scalars: one rule; tuples: rules, strictest first)."""

    conf_threshold: float
    reproj_px: float | tuple[float, ...]
    rel_depth: float | tuple[float, ...]
    min_views: int | tuple[int, ...]

    def __post_init__(self) -> None:
        from mscvp_lit.fusion.consistency import _as_rules

        _as_rules(self.reproj_px, self.rel_depth, self.min_views)  # raises on inconsistent rules

    def as_kwargs(self) -> dict[str, object]:
        return asdict(self)


_DYNAMIC_LEVELS = tuple(range(2, 11))

FUSION_PRESETS: dict[str, FusionThresholds] = {
    "cvp": FusionThresholds(conf_threshold=0.9, reproj_px=0.5, rel_depth=0.01, min_views=3),
    "mvsnet": FusionThresholds(conf_threshold=0.8, reproj_px=1.0, rel_depth=0.01, min_views=3),
    "dynamic": FusionThresholds(
        conf_threshold=0.8,
        reproj_px=tuple(n / 4 for n in _DYNAMIC_LEVELS),
        rel_depth=tuple(n / 1300 for n in _DYNAMIC_LEVELS),
        min_views=_DYNAMIC_LEVELS,
    ),
}


def fusion_preset(name: str) -> FusionThresholds:
    """The thresholds named ``name`` (one of ``FUSION_PRESETS``)."""
    if name not in FUSION_PRESETS:
        raise ValueError(f"unknown fusion preset {name!r}; choose one of {sorted(FUSION_PRESETS)}")
    return FUSION_PRESETS[name]
