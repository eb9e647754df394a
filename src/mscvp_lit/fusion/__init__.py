"""Depth-map fusion into coloured point clouds: :func:`fuse` with a named preset (geometric consistency or
Gipuma's fusibile rule) and Gipuma workspace export. ``python -m mscvp_lit.export`` fuses a finished test
run again (like the test loop). ``consistency``, ``fusibile``: the methods, each with its settings class
(a :class:`~mscvp_lit.fusion.settings.MethodSettings` that fuses); ``presets``: the registry of methods
and the named presets; ``rules``: consistency thresholds as rules; ``api``: :func:`fuse`, :func:`fuse_with`."""

from mscvp_lit.formats import write_ply
from mscvp_lit.fusion.api import fuse, fuse_with, fusion_settings
from mscvp_lit.fusion.consistency import FusionThresholds, consistency_mask, reproject_source
from mscvp_lit.fusion.fusibile import FusibileResult, FusibileSettings, fuse_fusibile
from mscvp_lit.fusion.gipuma import fusibile_command, read_dmb, write_gipuma_workspace
from mscvp_lit.fusion.inputs import FusionInputs, prepare_inputs
from mscvp_lit.fusion.presets import FUSION_PRESETS, FusionSettings, fusion_preset

__all__ = [
    "FUSION_PRESETS",
    "FusibileResult",
    "FusibileSettings",
    "FusionInputs",
    "FusionSettings",
    "FusionThresholds",
    "consistency_mask",
    "fuse",
    "fuse_fusibile",
    "fuse_with",
    "fusibile_command",
    "fusion_preset",
    "fusion_settings",
    "prepare_inputs",
    "read_dmb",
    "reproject_source",
    "write_gipuma_workspace",
    "write_ply",
]
