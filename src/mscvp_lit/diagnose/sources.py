"""Does a trained network use its source views? The source-view ablation.

Every validation (or test) sample is evaluated three times, as the app evaluates it
(``MVSModule.evaluate``):

- ``true``: the sample as it is;
- ``wrong``: the reference and all cameras unchanged, the source IMAGES taken from another sample of
  the split (``(i + n // 2) mod n``): what the network still gets right is its prior;
- ``no_parallax``: the reference image and camera standing in for every source: no photo-consistency
  cue exists, only single-image ones.

A network that matches has a clearly lower error with the true sources than with either ablation
(``uses_sources``: at least ``MIN_GAIN`` lower than with wrong sources, and lower than with no
parallax). Per stage it also reports the normalised entropy of the softmax and the band width (see
``mscvp_lit.diagnose.stages``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import torch
from torch.utils.data import Dataset, default_collate

from mscvp_lit.diagnose.stages import StageAccumulator, StageStatistics, stage_statistics
from mscvp_lit.evaluation.depth_metrics import PyramidDepthMetrics
from mscvp_lit.types import MVSBatch, NetworkOutput

MODES = ("true", "wrong", "no_parallax")
# the true sources must beat the wrong ones by this fraction of the wrong sources' error
MIN_GAIN = 0.15


@dataclass
class ModeResult:
    """One ablation mode over the whole split: MAE of the final depth and of every stage (coarsest
    first), and every stage's statistics."""

    mae: float
    stage_mae: list[float]
    stages: list[StageStatistics] = field(default_factory=list)


@dataclass
class SourceAblation:
    """The three modes (``MODES``) and the verdict."""

    samples: int
    modes: dict[str, ModeResult]

    @property
    def gain_over_wrong(self) -> float:
        """``1 - MAE(true) / MAE(wrong)``: the fraction of the error the true sources remove."""
        return 1.0 - self.modes["true"].mae / self.modes["wrong"].mae

    @property
    def uses_sources(self) -> bool:
        true = self.modes["true"].mae
        return self.gain_over_wrong >= MIN_GAIN and true < self.modes["no_parallax"].mae

    def to_dict(self) -> dict[str, Any]:
        return {
            "samples": self.samples,
            "modes": {name: asdict(result) for name, result in self.modes.items()},
            "gain_over_wrong": self.gain_over_wrong,
            "uses_sources": self.uses_sources,
        }


def wrong_sources(batch: MVSBatch, other: MVSBatch) -> MVSBatch:
    """``batch`` with the source images of ``other`` (same view count and size), cameras unchanged."""
    if other["images"].shape != batch["images"].shape:
        raise ValueError(
            f"the other sample's images {tuple(other['images'].shape)} differ in shape from "
            f"{tuple(batch['images'].shape)}: the ablation needs samples of one size and view count"
        )
    images = torch.cat([batch["images"][:, :1], other["images"][:, 1:]], dim=1)
    return {**batch, "images": images}  # type: ignore[typeddict-item]


def no_parallax(batch: MVSBatch) -> MVSBatch:
    """``batch`` with the reference image and camera as every source."""
    result = dict(batch)
    for key in ("images", "intrinsics", "extrinsics"):
        tensor = batch[key]  # type: ignore[literal-required]
        result[key] = tensor[:, :1].expand_as(tensor).clone()
    return result  # type: ignore[return-value]


def ablation_inputs(dataset: Dataset[Any], index: int) -> dict[str, MVSBatch]:
    """The three inputs of sample ``index`` of ``dataset`` (batch size 1), by mode."""
    count = len(dataset)  # type: ignore[arg-type]
    if count < 2:
        raise ValueError(
            f"the source ablation needs at least 2 samples in the split (another frame's sources), got {count}"
        )
    batch = default_collate([dataset[index]])
    other = default_collate([dataset[(index + count // 2) % count]])
    return {"true": batch, "wrong": wrong_sources(batch, other), "no_parallax": no_parallax(batch)}


@torch.no_grad()
def run_ablation(
    evaluate: Callable[[MVSBatch], NetworkOutput],
    dataset: Dataset[Any],
    max_samples: int | None = None,
) -> SourceAblation:
    """Evaluate every sample of ``dataset`` (with ground truth) in the three modes.

    Args:
        evaluate: the network as the app evaluates it (``MVSModule.evaluate``).
        dataset: samples with ``depth`` and ``mask``.
        max_samples: only the first ones (None: all).
    """
    count = len(dataset)  # type: ignore[arg-type]
    if max_samples is not None:
        count = min(count, max_samples)
    metrics = {mode: PyramidDepthMetrics(mode, ()) for mode in MODES}
    stages = {mode: StageAccumulator() for mode in MODES}
    used = 0
    for index in range(count):
        inputs = ablation_inputs(dataset, index)
        truth = inputs["true"]
        if "depth" not in truth:
            continue
        used += 1
        for mode, batch in inputs.items():
            output = evaluate(batch)
            levels = [level["depth"] for level in output["levels"]]
            metrics[mode].update(output["depth"], levels, truth["depth"], truth["mask"])
            stages[mode].update(stage_statistics(output["levels"], batch["depth_min"], batch["depth_max"]))
    if used == 0:
        raise ValueError("no sample of the split has ground-truth depth: nothing to ablate")
    modes = {}
    for mode in MODES:
        values = metrics[mode].compute()
        stage_keys = sorted(
            (k for k in values if k.startswith(f"{mode}/stage") and k.endswith("/mae")),
            key=lambda k: int(k.split("/")[1].removeprefix("stage")),
        )
        modes[mode] = ModeResult(
            mae=float(values[f"{mode}/mae"]),
            stage_mae=[float(values[k]) for k in stage_keys],
            stages=stages[mode].compute(),
        )
    return SourceAblation(samples=used, modes=modes)


def format_table(result: SourceAblation, unit: str = "") -> str:
    """A plain-text table: one row per mode, MAE of the final depth and per stage, entropy and band."""
    suffix = f" ({unit})" if unit else ""
    stages = len(result.modes["true"].stages)
    header = ["sources", f"MAE{suffix}"]
    header += [f"stage{i} MAE" for i in range(stages)]
    header += [f"stage{i} entropy" for i in range(stages)]
    header += [f"stage{i} band{suffix} [x range]" for i in range(stages)]
    rows = [header]
    for mode, item in result.modes.items():
        row = [mode, f"{item.mae:.1f}"]
        row += [f"{v:.1f}" for v in item.stage_mae]
        row += [f"{s.entropy:.3f}" for s in item.stages]
        row += [f"{s.band:.1f} [{s.band_rel:.3f}]" for s in item.stages]
        rows.append(row)
    widths = [max(len(r[c]) for r in rows) for c in range(len(header))]
    lines = ["  ".join(cell.rjust(w) for cell, w in zip(r, widths)) for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    verdict = "uses its source views" if result.uses_sources else "does NOT use its source views"
    lines.append(
        f"{result.samples} samples; true sources remove {100 * result.gain_over_wrong:.1f} % of the "
        f"error with wrong sources (>= {100 * MIN_GAIN:.0f} % and below no parallax to count): "
        f"the network {verdict}"
    )
    return "\n".join(lines)
