"""Named fusion presets: a method with its thresholds.

Geometric consistency (``consistency.py``, :class:`FusionThresholds`):

- ``cvp``: the CVP-MVSNet python filter (confidence > 0.9, 0.5 px, 1 % relative depth, >= 3 sources).
- ``mvsnet``: MVSNet-pytorch / CasMVSNet (confidence > 0.8, 1 px, 1 %, >= 3 sources).
- ``dynamic``: the dynamic consistency check of D2HC-RMVSNet (Yan et al., "Dense Hybrid Recurrent
  Multi-view Stereo Net with Dynamic Consistency Checking", ECCV 2020), in the form used by later
  open-source MVS fusion scripts: a pixel is kept when, for some n in 2..10, at least n sources agree
  within n/4 px reprojection error and n/1300 relative depth difference (more agreeing views allow looser
  per-view thresholds), here with confidence > 0.8 (the MVSNet-pytorch value).
- ``synthetic``: loose thresholds for the main job on the built-in synthetic scenes (confidence > 0.5,
  2 px, 5 %, >= 2 sources), where a network trained for minutes keeps its confidence near 0.6 and its
  depth error at a few percent. Not a published setting.

Gipuma's fusibile (``fusibile.py``, :class:`FusibileSettings`):

- ``fusibile``: what the paper used, with the settings of the released MSCVP fusion scripts: probability
  >= 0.8, disparity threshold 0.13, >= 3 consistent views, MVSNet-style input (no normal test).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar, TypeVar

from mscvp_lit.fusion.rules import as_rules

_S = TypeVar("_S", bound="_Settings")


@dataclass(frozen=True)
class Flag:
    """A setting's option of the re-fuse command (``--conf-threshold VALUE`` for ``conf_threshold``):
    ``type`` parses the value, ``help`` is its help text. Settings without one are given in the config
    (``fusion_overrides``) or as keywords of :func:`mscvp_lit.fusion.fuse` only."""

    type: Callable[[str], object]
    help: str


def option(type: Callable[[str], object], help: str) -> dict[str, Flag]:
    """The ``metadata`` of a settings field that has a command-line option."""
    return {"flag": Flag(type, help)}


class _Settings:
    """Shared behaviour of the settings dataclasses: kwargs view and validated overrides."""

    method: ClassVar[str]

    def as_kwargs(self) -> dict[str, object]:
        return asdict(self)  # type: ignore[call-overload]

    def with_overrides(self: _S, **overrides: Any) -> _S:
        """A copy with the non-None ``overrides`` replacing fields; a key the method lacks is an error."""
        return self.override({k: v for k, v in overrides.items() if v is not None})

    def override(self: _S, overrides: Mapping[str, Any], preset: str | None = None) -> _S:
        """A copy with ``overrides`` replacing fields (a None value keeps the field); every key must be a
        field of the method. ``preset``: the overrides are that preset's config ``fusion_overrides``
        (the error names them so)."""
        allowed = sorted(self.as_kwargs())
        unknown = sorted(set(overrides) - set(allowed))
        if unknown and preset is not None:
            raise ValueError(f"unknown fusion_overrides {unknown} for preset {preset!r}; allowed {allowed}")
        if unknown:
            raise ValueError(
                f"fusion: {unknown} do not apply to the {self.method} method; its settings are {allowed}"
            )
        given = {k: v for k, v in overrides.items() if v is not None}
        return dataclasses.replace(self, **given)  # type: ignore[type-var]


@dataclass(frozen=True)
class FusionThresholds(_Settings):
    """Geometric-consistency settings (scalars: one rule; tuples: rules, strictest first)."""

    method: ClassVar[str] = "geometric"

    conf_threshold: float = field(metadata=option(float, "override the preset's value"))
    reproj_px: float | tuple[float, ...] = field(metadata=option(float, "override (single rule)"))
    rel_depth: float | tuple[float, ...] = field(metadata=option(float, "override (single rule)"))
    min_views: int | tuple[int, ...] = field(metadata=option(int, "override (single rule)"))

    def __post_init__(self) -> None:
        if not 0 <= self.conf_threshold <= 1:
            raise ValueError(f"fusion: conf_threshold must be in [0, 1], got {self.conf_threshold!r}")
        as_rules(self.reproj_px, self.rel_depth, self.min_views)  # raises on inconsistent rules


@dataclass(frozen=True)
class FusibileSettings(_Settings):
    """fusibile settings (see ``fusibile.py``).

    conf_threshold: depths with probability below it are zeroed first (MVSNet's ``probability_filter``:
        a pixel survives when probability >= the threshold). disp_threshold: fusibile ``--disp_thresh``.
    min_views: ``--num_consistent``. shared_intrinsics: build every camera from the first view's K, as
        fusibile does (False: each view's own K). image_rows: None, or the height of the images fusibile
        is handed when it exceeds the depth maps': the released ``depthfusion.py`` copies the uncropped
        1600x1200 DTU images beside 1600x1184 depth maps, fusibile runs over the images' rows and its
        clamped texture reads give rows 1184-1199 the depth of row 1183 (``image_rows=1200`` reproduces
        that; None fuses the depth maps' own rows, the paper's 1184 crop).
    """

    method: ClassVar[str] = "fusibile"

    conf_threshold: float
    disp_threshold: float = field(metadata=option(float, "override (fusibile)"))
    min_views: int
    shared_intrinsics: bool = True
    image_rows: int | None = field(
        default=None, metadata=option(int, "fusibile: rows of the images (1200: the released DTU run)")
    )

    def __post_init__(self) -> None:
        if not 0 <= self.conf_threshold <= 1:
            raise ValueError(f"fusibile: conf_threshold must be in [0, 1], got {self.conf_threshold!r}")
        if not self.disp_threshold > 0:
            raise ValueError(f"fusibile: disp_threshold must be > 0, got {self.disp_threshold!r}")
        if isinstance(self.min_views, bool) or not isinstance(self.min_views, int) or self.min_views < 0:
            raise ValueError(f"fusibile: min_views must be an integer >= 0, got {self.min_views!r}")
        if not isinstance(self.shared_intrinsics, bool):
            raise ValueError(
                f"fusibile: shared_intrinsics must be true/false, got {self.shared_intrinsics!r}"
            )
        rows = self.image_rows
        if rows is not None and (isinstance(rows, bool) or not isinstance(rows, int) or rows < 1):
            raise ValueError(f"fusibile: image_rows must be a positive integer or null, got {rows!r}")


FusionSettings = FusionThresholds | FusibileSettings
SETTINGS_CLASSES: tuple[type[FusionThresholds], type[FusibileSettings]] = (FusionThresholds, FusibileSettings)


def setting_names() -> tuple[str, ...]:
    """Every setting of every method, in declaration order (geometric first): the keywords of
    :func:`mscvp_lit.fusion.fuse`."""
    names = [f.name for cls in SETTINGS_CLASSES for f in dataclasses.fields(cls)]
    return tuple(dict.fromkeys(names))


def setting_flags() -> dict[str, Flag]:
    """Setting name -> its command-line option, for the settings that have one (in :func:`setting_names`
    order; a setting two methods share is declared with its option once)."""
    flags: dict[str, Flag] = {}
    for cls in SETTINGS_CLASSES:
        for setting in dataclasses.fields(cls):
            if "flag" in setting.metadata:
                flags.setdefault(setting.name, setting.metadata["flag"])
    return flags


_DYNAMIC_LEVELS = tuple(range(2, 11))

FUSION_PRESETS: dict[str, FusionSettings] = {
    "cvp": FusionThresholds(conf_threshold=0.9, reproj_px=0.5, rel_depth=0.01, min_views=3),
    "mvsnet": FusionThresholds(conf_threshold=0.8, reproj_px=1.0, rel_depth=0.01, min_views=3),
    "dynamic": FusionThresholds(
        conf_threshold=0.8,
        reproj_px=tuple(n / 4 for n in _DYNAMIC_LEVELS),
        rel_depth=tuple(n / 1300 for n in _DYNAMIC_LEVELS),
        min_views=_DYNAMIC_LEVELS,
    ),
    "fusibile": FusibileSettings(conf_threshold=0.8, disp_threshold=0.13, min_views=3),
    "synthetic": FusionThresholds(conf_threshold=0.5, reproj_px=2.0, rel_depth=0.05, min_views=2),
    # own photos (data=mvsnet_folder): chosen on 71 real hand-held frames (experiments/README.md, "A dense
    # cloud from own photos"): 14 % of the views' pixels at the depth maps' own accuracy
    "photos": FusionThresholds(conf_threshold=0.6, reproj_px=1.0, rel_depth=0.01, min_views=2),
}


def fusion_preset(name: str) -> FusionSettings:
    """The settings named ``name`` (one of ``FUSION_PRESETS``)."""
    if name not in FUSION_PRESETS:
        raise ValueError(f"unknown fusion preset {name!r}; choose one of {sorted(FUSION_PRESETS)}")
    return FUSION_PRESETS[name]
