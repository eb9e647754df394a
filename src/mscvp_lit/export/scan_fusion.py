"""A fusion preset with its settings, applied to one scan: the fused cloud, or a fusibile workspace."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mscvp_lit.export.scan import ScanViews
from mscvp_lit.fusion import FusionSettings, fuse_with, fusion_preset, prepare_inputs, write_gipuma_workspace


@dataclass(frozen=True)
class ScanFusion:
    """``preset``: a name of ``FUSION_PRESETS``; ``settings``: its settings with any overrides applied."""

    preset: str
    settings: FusionSettings

    @classmethod
    def from_config(cls, preset: str, overrides: Mapping[str, Any] | None = None) -> ScanFusion:
        """The preset with ``overrides`` (config values: lists become tuples) replacing its settings;
        raises ValueError naming a key the preset lacks."""
        given = {
            k: tuple(v) if isinstance(v, Sequence) and not isinstance(v, str) else v
            for k, v in dict(overrides or {}).items()
        }
        return cls(preset, fusion_preset(preset).override(given, preset=preset))

    def fuse(self, scan: ScanViews, device: torch.device | str = "cpu") -> tuple[np.ndarray, np.ndarray]:
        """Fuse the scan's views on ``device``: points [N,3] float32, colors [N,3] uint8."""

        def tensor(array: np.ndarray) -> torch.Tensor:
            return torch.from_numpy(array).to(device)

        images = None if scan.images is None else tensor(scan.images)
        inputs = prepare_inputs(
            tensor(scan.depths),
            tensor(scan.confidences),
            tensor(scan.intrinsics),
            tensor(scan.extrinsics),
            images,
        )
        return fuse_with(self.settings, inputs, scan.sources, preset=self.preset)

    def write_gipuma_workspace(self, scan: ScanViews, folder: Path) -> Path:
        """A fusibile workspace of the scan (depths below the preset's confidence threshold zeroed)."""
        return write_gipuma_workspace(
            folder,
            [f"{v:08d}.png" for v in scan.views],
            scan.depths,
            scan.confidences,
            scan.intrinsics,
            scan.extrinsics,
            scan.images,
            conf_threshold=self.settings.conf_threshold,
        )
