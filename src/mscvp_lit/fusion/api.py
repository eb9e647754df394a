"""The fusion entry points: :func:`fuse` runs a named preset's method with its thresholds given as
keywords; :func:`fuse_with` runs a settings object (each method's settings class fuses).

The keywords of :func:`fuse` after ``preset`` are the settings of the methods (``setting_names()``,
declared by the settings dataclasses); ``tests/test_fusion_settings.py`` checks that they agree."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mscvp_lit.fusion.inputs import ArrayLike, FusionInputs, check_pairs, prepare_inputs
from mscvp_lit.fusion.presets import FusionSettings, fusion_preset


def fusion_settings(preset: str = "cvp", **overrides: object) -> FusionSettings:
    """The preset's settings with the non-None ``overrides`` replacing them (errors name bad keys/values)."""
    return fusion_preset(preset).with_overrides(**overrides)


def fuse(
    depths: ArrayLike,
    confidences: ArrayLike,
    intrinsics: ArrayLike,
    extrinsics: ArrayLike,
    pairs: Sequence[Sequence[int]] | None,
    images: ArrayLike | None = None,
    *,
    preset: str = "cvp",
    conf_threshold: float | None = None,
    reproj_px: float | Sequence[float] | None = None,
    rel_depth: float | Sequence[float] | None = None,
    min_views: int | Sequence[int] | None = None,
    disp_threshold: float | None = None,
    shared_intrinsics: bool | None = None,
    image_rows: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Fuse per-view depth maps into one coloured point cloud with the method and thresholds of ``preset``.

    Args:
        depths: [V,H,W] depth maps (<= 0 = no depth). confidences: [V,H,W] in [0,1].
        intrinsics: [V,3,3] at the depth maps' resolution. extrinsics: [V,4,4] world-to-camera.
        pairs: per view, the source view indices (into V) to check against, best first. The fusibile
            method checks every view against all others and ignores them (None is allowed there).
        images: [V,H,W,3] uint8 RGB or None (then all points are grey 128).
        preset: a name of ``FUSION_PRESETS``; its method is geometric consistency (``consistency.py``,
            :class:`FusionThresholds`) or Gipuma's fusibile rule (``fusibile.py``, :class:`FusibileSettings`).
        conf_threshold, reproj_px, rel_depth, min_views, disp_threshold, shared_intrinsics, image_rows: override the
            preset's value when given; a setting the preset's method lacks is an error (geometric:
            conf_threshold, reproj_px, rel_depth, min_views; fusibile: conf_threshold, disp_threshold,
            min_views, shared_intrinsics, image_rows).
    Returns:
        points [N,3] float32 world coordinates, colors [N,3] uint8 (numpy). Work runs on the device of
        ``depths`` (a CUDA tensor fuses on that GPU).
    """
    overrides = {
        "conf_threshold": conf_threshold,
        "reproj_px": reproj_px,
        "rel_depth": rel_depth,
        "min_views": min_views,
        "disp_threshold": disp_threshold,
        "shared_intrinsics": shared_intrinsics,
        "image_rows": image_rows,
    }
    settings = fusion_settings(preset, **overrides)
    inputs = prepare_inputs(depths, confidences, intrinsics, extrinsics, images)
    return fuse_with(settings, inputs, pairs, preset=preset)


def fuse_with(
    settings: FusionSettings,
    inputs: FusionInputs,
    pairs: Sequence[Sequence[int]] | None,
    preset: str | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Fuse ``inputs`` (:func:`~mscvp_lit.fusion.inputs.prepare_inputs`) with validated ``settings``: the
    method's settings object does the fusing. ``pairs`` as in :func:`fuse`; ``preset`` names the
    settings in errors. Returns points [N,3] float32, colors [N,3] uint8."""
    if pairs is None and settings.needs_pairs:
        which = f"preset {preset!r}" if preset is not None else f"the {settings.method} method"
        raise ValueError(f"fuse: {which} needs pairs (per view, its source view indices)")
    checked = None if pairs is None else check_pairs(pairs, inputs.depths.shape[0])
    return settings.fuse(inputs, checked)
