"""Per-stage entropy and band width: the statistics, their logging in training and validation, and
the collapse warning."""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import hydra
import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from mscvp_lit.diagnose.stages import (
    StageAccumulator,
    StageStatistics,
    band_width,
    collapsed_stages,
    normalised_entropy,
    stage_statistics,
)
from mscvp_lit.models.module import MVSModule

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


@pytest.fixture(autouse=True)
def _fresh_hydra() -> Iterator[None]:
    GlobalHydra.instance().clear()
    yield
    GlobalHydra.instance().clear()


def test_entropy_is_one_when_uniform_and_zero_when_one_hot() -> None:
    uniform = torch.full((2, 8, 3, 4), 1 / 8)
    assert torch.allclose(normalised_entropy(uniform), torch.ones(2, 3, 4))
    one_hot = torch.zeros(2, 8, 3, 4)
    one_hot[:, 5] = 1.0
    assert torch.equal(normalised_entropy(one_hot), torch.zeros(2, 3, 4))
    half = torch.zeros(1, 4, 1, 1)
    half[:, :2] = 0.5  # two of four equally likely: log 2 / log 4
    assert math.isclose(float(normalised_entropy(half)), 0.5, rel_tol=1e-6)
    with pytest.raises(ValueError, match=r"\[B,D,h,w\]"):
        normalised_entropy(uniform[0])


def test_band_is_in_depth_units_and_in_units_of_the_range() -> None:
    hyps = torch.stack([torch.full((2, 3), 100.0 + 10.0 * d) for d in range(8)]).unsqueeze(0)  # [1,8,2,3]
    hyps = torch.cat([hyps, 2 * hyps])
    assert torch.equal(band_width(hyps), torch.stack([torch.full((2, 3), 70.0), torch.full((2, 3), 140.0)]))
    level = {"prob": torch.full((2, 8, 2, 3), 1 / 8), "hypotheses": hyps}
    (stats,) = stage_statistics([level], torch.tensor([0.0, 0.0]), torch.tensor([700.0, 280.0]))  # type: ignore[list-item]
    assert math.isclose(stats.band, 105.0) and math.isclose(stats.band_rel, (0.1 + 0.5) / 2)
    with pytest.raises(ValueError, match="depth_max must exceed depth_min"):
        stage_statistics([level], torch.tensor([1.0, 0.0]), torch.tensor([1.0, 1.0]))  # type: ignore[list-item]


def test_accumulator_weights_batches_and_finds_collapsed_stages() -> None:
    acc = StageAccumulator()
    acc.update([StageStatistics(0.0, 10.0, 0.1), StageStatistics(0.9, 5.0, 0.05)], batch_size=3)
    acc.update([StageStatistics(0.04, 20.0, 0.2), StageStatistics(0.3, 1.0, 0.01)], batch_size=1)
    mean = acc.compute()
    assert math.isclose(mean[0].entropy, 0.01) and math.isclose(mean[0].band, 12.5)
    assert collapsed_stages(mean) == [0]
    with pytest.raises(ValueError, match="stages"):
        acc.update([StageStatistics(0.0, 1.0, 0.1)])
    acc.reset()
    assert acc.compute() == []


def _module() -> MVSModule:
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("main")
    torch.manual_seed(0)
    return hydra.utils.instantiate(cfg.model)


def _batch() -> dict[str, Any]:
    gen = torch.Generator().manual_seed(1)
    views, height, width = 3, 32, 40
    k = torch.tensor([[1.2 * width, 0, width / 2], [0, 1.2 * width, height / 2], [0, 0, 1]])
    extrinsics = torch.eye(4).expand(1, views, 4, 4).clone()
    for v in range(1, views):
        extrinsics[:, v, 0, 3] = -15.0 * v
    return {
        "images": torch.rand(1, views, 3, height, width, generator=gen),
        "intrinsics": k.expand(1, views, 3, 3).clone(),
        "extrinsics": extrinsics,
        "depth_min": torch.tensor([425.0], dtype=torch.float64),
        "depth_max": torch.tensor([935.0], dtype=torch.float64),
        "depth": 600.0 + 100.0 * torch.rand(1, height, width, generator=gen),
        "mask": torch.ones(1, height, width, dtype=torch.bool),
        "scan": ["scan1"],
        "view_ids": torch.tensor([[0, 1, 2]]),
    }


def test_training_and_validation_log_every_stage(monkeypatch: pytest.MonkeyPatch) -> None:
    module = _module()
    logged: dict[str, float] = {}
    monkeypatch.setattr(module, "log", lambda key, value, **kw: logged.__setitem__(key, float(value)))
    module.training_step(_batch(), 0)  # type: ignore[arg-type]
    for stage in range(3):
        assert 0.0 < logged[f"train/stage{stage}/entropy"] <= 1.0
        assert logged[f"train/stage{stage}/band"] > 0.0
        assert 0.0 < logged[f"train/stage{stage}/band_rel"] <= 1.0 + 1e-6
    # the coarsest stage's band is the whole range
    assert math.isclose(logged["train/stage0/band"], 510.0, rel_tol=1e-5)
    module.eval()
    with torch.no_grad():
        module.validation_step(_batch(), 0)  # type: ignore[arg-type]
        module.validation_step(_batch(), 1)  # type: ignore[arg-type]
    module.on_validation_epoch_end()
    for stage in range(3):
        assert 0.0 < logged[f"val/stage{stage}/entropy"] <= 1.0
        assert f"val/stage{stage}/band_rel" in logged


def test_a_collapsed_validation_pass_warns(monkeypatch: pytest.MonkeyPatch) -> None:
    module = _module()
    monkeypatch.setattr(module, "log", lambda *a, **kw: None)
    module.val_stages.update([StageStatistics(0.3, 1.0, 0.1), StageStatistics(0.015, 1.0, 0.1)])
    module.val_stages.update([StageStatistics(0.3, 1.0, 0.1), StageStatistics(0.019, 1.0, 0.1)])
    with pytest.warns(UserWarning, match=r"stage1 0\.0170 has collapsed"):
        module.on_validation_epoch_end()
    assert module.val_stages.count == 0  # reset for the next pass
    # one batch above the threshold keeps the pass's mean above it: no warning
    module.val_stages.update([StageStatistics(0.3, 1.0, 0.1), StageStatistics(0.001, 1.0, 0.1)])
    module.val_stages.update([StageStatistics(0.3, 1.0, 0.1), StageStatistics(0.05, 1.0, 0.1)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        module.on_validation_epoch_end()
