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

from mscvp_lit.fusion.consistency import FusionThresholds
from mscvp_lit.fusion.fusibile import FusibileSettings
from mscvp_lit.fusion.settings import Flag, MethodSettings

# the fusion methods: one settings class each (a MethodSettings dataclass, in the method's own module)
SETTINGS_CLASSES: tuple[type[MethodSettings], ...] = (FusionThresholds, FusibileSettings)
FusionSettings = MethodSettings


def setting_names() -> tuple[str, ...]:
    """Every setting of every method, in declaration order (geometric first): the keywords of
    :func:`mscvp_lit.fusion.fuse`."""
    names = [f.name for cls in SETTINGS_CLASSES for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    return tuple(dict.fromkeys(names))


def setting_flags() -> dict[str, Flag]:
    """Setting name -> its command-line option, for the settings that have one (in :func:`setting_names`
    order; a setting two methods share is declared with its option once)."""
    flags: dict[str, Flag] = {}
    for cls in SETTINGS_CLASSES:
        for setting in dataclasses.fields(cls):  # type: ignore[arg-type]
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
