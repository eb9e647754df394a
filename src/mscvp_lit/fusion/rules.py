"""Geometric-consistency rules: scalar-or-sequence thresholds as a list of (reproj_px, rel_depth,
min_views) rules. Checked and applied by ``consistency.py`` (its settings class and its fusion)."""

from __future__ import annotations

from collections.abc import Sequence


def as_rules(
    reproj_px: float | Sequence[float], rel_depth: float | Sequence[float], min_views: int | Sequence[int]
) -> list[tuple[float, float, int]]:
    """Normalise scalar-or-sequence thresholds to a list of (reproj_px, rel_depth, min_views) rules.

    Raises ValueError for sequences of different lengths or out-of-range values.
    """
    values = [reproj_px, rel_depth, min_views]
    lengths = {len(v) for v in values if isinstance(v, Sequence)}
    if len(lengths) > 1:
        raise ValueError(f"fusion thresholds: rule sequences differ in length: {lengths}")
    n = lengths.pop() if lengths else 1
    if n == 0:
        raise ValueError("fusion thresholds: empty rule sequence")
    expanded = [list(v) if isinstance(v, Sequence) else [v] * n for v in values]
    rules = [(float(p), float(r), int(m)) for p, r, m in zip(*expanded)]
    for p, r, m in rules:
        if p <= 0 or r <= 0 or m < 0:
            raise ValueError(
                f"fusion thresholds: invalid consistency rule reproj_px={p}, rel_depth={r}, min_views={m}"
            )
    return rules
