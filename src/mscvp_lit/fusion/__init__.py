"""Depth-map fusion into coloured point clouds: :func:`fuse` with a named preset (geometric consistency or
Gipuma's fusibile rule) and Gipuma workspace export. ``python -m mscvp_lit.export`` fuses a finished test
run again (like the test loop). ``rules``, ``presets``: the settings; ``consistency``, ``fusibile``: the
methods; ``api``: :func:`fuse`."""

from mscvp_lit.formats import write_ply
from mscvp_lit.fusion.api import fuse, fusion_settings
from mscvp_lit.fusion.consistency import consistency_mask, reproject_source
from mscvp_lit.fusion.fusibile import FusibileResult, fuse_fusibile
from mscvp_lit.fusion.gipuma import fusibile_command, read_dmb, write_gipuma_workspace
from mscvp_lit.fusion.presets import (
    FUSION_PRESETS,
    FusibileSettings,
    FusionSettings,
    FusionThresholds,
    fusion_preset,
)

__all__ = [
    "FUSION_PRESETS",
    "FusibileResult",
    "FusibileSettings",
    "FusionSettings",
    "FusionThresholds",
    "consistency_mask",
    "fuse",
    "fuse_fusibile",
    "fusibile_command",
    "fusion_preset",
    "fusion_settings",
    "read_dmb",
    "reproject_source",
    "write_gipuma_workspace",
    "write_ply",
]
