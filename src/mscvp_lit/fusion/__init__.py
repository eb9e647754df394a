"""Depth-map fusion: geometric-consistency filtering into coloured point clouds, Gipuma export."""

from mscvp_lit.fusion.consistency import consistency_mask, fuse, reproject_source
from mscvp_lit.fusion.gipuma import fusibile_command, read_dmb, write_gipuma_workspace
from mscvp_lit.fusion.presets import FUSION_PRESETS, FusionThresholds, fusion_preset

__all__ = [
    "FUSION_PRESETS",
    "FusionThresholds",
    "consistency_mask",
    "fuse",
    "fusibile_command",
    "fusion_preset",
    "read_dmb",
    "reproject_source",
    "write_gipuma_workspace",
]
