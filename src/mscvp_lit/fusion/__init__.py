"""Depth-map fusion: geometric-consistency filtering into coloured point clouds, Gipuma export,
re-fusion of a test run folder (``python -m mscvp_lit.fusion``)."""

from mscvp_lit.fusion.consistency import consistency_mask, fuse, reproject_source
from mscvp_lit.fusion.gipuma import fusibile_command, read_dmb, write_gipuma_workspace
from mscvp_lit.fusion.ply import write_ply
from mscvp_lit.fusion.presets import FUSION_PRESETS, FusionThresholds, fusion_preset
from mscvp_lit.fusion.run_dir import load_run_scan, run_scans

__all__ = [
    "FUSION_PRESETS",
    "FusionThresholds",
    "consistency_mask",
    "fuse",
    "fusibile_command",
    "fusion_preset",
    "load_run_scan",
    "read_dmb",
    "reproject_source",
    "run_scans",
    "write_gipuma_workspace",
    "write_ply",
]
