"""MVSModule: the non-finite-loss guard takes its switch from the config and its hint from the loss."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import hydra
import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from mscvp_lit.losses import PaperLoss, ReleasedLoss
from mscvp_lit.models.module import MVSModule, NonFiniteLossError

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


@pytest.fixture(autouse=True)
def _fresh_hydra() -> Iterator[None]:
    GlobalHydra.instance().clear()
    yield
    GlobalHydra.instance().clear()


def _module(loss: torch.nn.Module, stop: bool = True) -> MVSModule:
    net = torch.nn.Linear(1, 1)
    return MVSModule(net, loss, optimizer=torch.optim.Adam, stop_on_nonfinite=stop)


BATCH = {"scan": ["scan24"], "view_ids": torch.tensor([[3, 1, 2]])}


def test_nonfinite_message_carries_the_loss_hint() -> None:
    terms = {"total": torch.tensor(float("inf")), "stage1_focal": torch.tensor(float("inf"))}
    with pytest.raises(NonFiniteLossError, match=r"scan24/view3.*stage1_focal.*overflows float32") as info:
        _module(ReleasedLoss())._non_finite("loss", BATCH, terms)  # type: ignore[arg-type]
    assert "stop_on_nonfinite_loss=false" in str(info.value)
    with pytest.raises(NonFiniteLossError) as plain:
        _module(PaperLoss())._non_finite("loss", BATCH, terms)  # type: ignore[arg-type]
    assert "overflows" not in str(plain.value)
    skipping = _module(PaperLoss(), stop=False)
    with pytest.warns(UserWarning, match="the batch is skipped"):
        skipping._non_finite("loss", BATCH, terms)  # type: ignore[arg-type]
    assert skipping.skipped_batches == 1


@pytest.mark.parametrize("flag", [True, False])
def test_stop_on_nonfinite_comes_from_the_top_level_flag(flag: bool) -> None:
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("main", overrides=[f"stop_on_nonfinite_loss={str(flag).lower()}"])
    module = hydra.utils.instantiate(cfg.model)
    assert module.stop_on_nonfinite is flag
    assert module.hparams["stop_on_nonfinite"] is flag
