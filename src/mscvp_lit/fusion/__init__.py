"""Depth-map fusion into coloured point clouds: :func:`fuse` with a named preset (geometric consistency or
Gipuma's fusibile rule), Gipuma workspace export, re-fusion of a test run folder
(``python -m mscvp_lit.fusion``)."""

from mscvp_lit.fusion.api import fuse, fusion_settings
from mscvp_lit.fusion.consistency import consistency_mask, reproject_source
from mscvp_lit.fusion.fusibile import FusibileResult, fuse_fusibile
from mscvp_lit.fusion.gipuma import fusibile_command, read_dmb, write_gipuma_workspace
from mscvp_lit.fusion.ply import write_ply
from mscvp_lit.fusion.presets import (
    FUSION_PRESETS,
    FusibileSettings,
    FusionSettings,
    FusionThresholds,
    fusion_preset,
)
from mscvp_lit.fusion.run_dir import load_run_scan, run_scans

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
    "load_run_scan",
    "read_dmb",
    "reproject_source",
    "run_scans",
    "write_gipuma_workspace",
    "write_ply",
]
