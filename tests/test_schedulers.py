"""mscvp_lit.models.schedulers.WarmupMultiStepLR: the warm-up's factors, MultiStepLR after it, and the
override that selects it."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import hydra
import pytest
import torch
from torch.optim.lr_scheduler import LRScheduler, MultiStepLR

from helpers import compose_app
from mscvp_lit.models.schedulers import WarmupMultiStepLR

MILESTONES = [10, 12, 14, 20]


def _rates(make: Callable[[torch.optim.Optimizer], LRScheduler], epochs: int = 22) -> list[float]:
    optimizer = torch.optim.SGD([torch.zeros(1, requires_grad=True)], lr=1e-3)
    scheduler = make(optimizer)
    rates = []
    for _ in range(epochs):
        rates.append(optimizer.param_groups[0]["lr"])
        optimizer.step()
        scheduler.step()
    return rates


def test_the_warm_up_rises_linearly_then_the_milestones_halve() -> None:
    rates = _rates(
        lambda o: WarmupMultiStepLR(o, MILESTONES, gamma=0.5, warmup_epochs=3, warmup_start_factor=0.1)
    )
    assert rates[:4] == pytest.approx([1e-4, 4e-4, 7e-4, 1e-3])
    multistep = _rates(lambda o: MultiStepLR(o, MILESTONES, gamma=0.5))
    assert rates[3:] == pytest.approx(multistep[3:])
    assert rates[10] == pytest.approx(5e-4) and rates[21] == pytest.approx(1e-3 / 16)


def test_no_warm_up_is_multistep() -> None:
    rates = _rates(lambda o: WarmupMultiStepLR(o, MILESTONES, gamma=0.5, warmup_epochs=0))
    assert rates == pytest.approx(_rates(lambda o: MultiStepLR(o, MILESTONES, gamma=0.5)))


def test_a_warm_up_longer_than_a_milestone_multiplies_both() -> None:
    rates = _rates(
        lambda o: WarmupMultiStepLR(o, [1], gamma=0.5, warmup_epochs=2, warmup_start_factor=0.2), 3
    )
    assert rates == pytest.approx([2e-4, 0.6 * 0.5 * 1e-3, 0.5e-3])


@pytest.mark.parametrize(("key", "value"), [("warmup_epochs", -1), ("warmup_start_factor", 0.0)])
def test_bad_warm_up_values_are_refused(key: str, value: float) -> None:
    optimizer = torch.optim.SGD([torch.zeros(1, requires_grad=True)], lr=1e-3)
    with pytest.raises(ValueError, match=key):
        WarmupMultiStepLR(optimizer, MILESTONES, **{key: value})  # type: ignore[arg-type]


@pytest.mark.parametrize("data", ["blendedmvs", "mvsnet_folder", "dtu", "synthetic"])
def test_no_data_option_warms_up_unless_asked(tmp_path: Path, data: str) -> None:
    """The paper's schedule by default; the warm-up of experiments/README.md by its documented override."""
    cfg = compose_app([f"data={data}", f"data.root={tmp_path}"], tmp_path)
    scheduler = hydra.utils.instantiate(cfg.model).configure_optimizers()["lr_scheduler"]["scheduler"]
    assert type(scheduler) is MultiStepLR
    warm = compose_app(
        [
            f"data={data}",
            f"data.root={tmp_path}",
            "model.scheduler._target_=mscvp_lit.models.schedulers.WarmupMultiStepLR",
            "+model.scheduler.warmup_epochs=3",
        ],
        tmp_path,
    )
    scheduler = hydra.utils.instantiate(warm.model).configure_optimizers()["lr_scheduler"]["scheduler"]
    assert isinstance(scheduler, WarmupMultiStepLR) and scheduler.milestones == MILESTONES
    assert scheduler.factor(0) == pytest.approx(0.1) and scheduler.factor(3) == 1.0
