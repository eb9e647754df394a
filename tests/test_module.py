"""MVSModule: the non-finite-loss guard (switch from the config, hint from the loss); evaluation BatchNorm."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import hydra
import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from mscvp_lit.errors import NonFiniteLossError
from mscvp_lit.losses import PaperLoss, ReleasedLoss
from mscvp_lit.models.batch_forward import split_batch
from mscvp_lit.models.module import MVSModule

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


@pytest.fixture(autouse=True)
def _fresh_hydra() -> Iterator[None]:
    GlobalHydra.instance().clear()
    yield
    GlobalHydra.instance().clear()


def _module(loss: torch.nn.Module, stop: bool = True) -> MVSModule:
    net = torch.nn.Linear(1, 1)
    return MVSModule(net, loss, optimizer=torch.optim.Adam, stop_on_nonfinite_loss=stop)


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
    assert module.stop_on_nonfinite_loss is flag
    assert module.hparams["stop_on_nonfinite_loss"] is flag


def _mscvp_module(*overrides: str) -> MVSModule:
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("main", overrides=list(overrides))
    torch.manual_seed(0)
    module = hydra.utils.instantiate(cfg.model)
    module.eval()
    gen = torch.Generator().manual_seed(3)
    for m in module.modules():  # running statistics unlike any volume's own
        if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
            m.running_mean.normal_(0.0, 0.3, generator=gen)
            m.running_var.uniform_(0.5, 1.5, generator=gen)
    return module


def _two_sample_batch() -> dict:
    gen = torch.Generator().manual_seed(1)
    batch, views, height, width = 2, 3, 32, 40
    k = torch.tensor([[1.2 * width, 0, width / 2], [0, 1.2 * width, height / 2], [0, 0, 1]])
    extrinsics = torch.eye(4).expand(batch, views, 4, 4).clone()
    for v in range(1, views):
        extrinsics[:, v, 0, 3] = -15.0 * v
    return {
        # the second sample much darker: per-sample statistics differ from the pair's
        "images": torch.rand(batch, views, 3, height, width, generator=gen)
        * torch.tensor([1.0, 0.2]).view(2, 1, 1, 1, 1),
        "intrinsics": k.expand(batch, views, 3, 3).clone(),
        "extrinsics": extrinsics,
        "depth_min": torch.tensor([400.0, 420.0], dtype=torch.float64),
        "depth_max": torch.tensor([800.0, 760.0], dtype=torch.float64),
        "scan": ["a", "b"],
        "view_ids": torch.tensor([[0, 1, 2], [3, 4, 5]]),
    }


def test_default_model_evaluates_each_sample_with_its_own_batchnorm_statistics() -> None:
    """The default model validates and tests with batch statistics, one sample at a time: a sample's
    depth does not depend on the batch it is in, nor on the running statistics."""
    module = _mscvp_module()
    assert module.test_batchnorm == "batch"
    batch = _two_sample_batch()
    before = {k: v.clone() for k, v in module.state_dict().items()}
    with torch.no_grad():
        together = module.evaluate(batch)  # type: ignore[arg-type]
        alone = [module.evaluate(sample) for sample in split_batch(batch)]  # type: ignore[arg-type]
        running = module(batch)
    for index, single in enumerate(alone):
        torch.testing.assert_close(together["depth"][index : index + 1], single["depth"])
        for level, single_level in zip(together["levels"], single["levels"]):
            torch.testing.assert_close(level["prob"][index : index + 1], single_level["prob"])
    assert (together["depth"] - running["depth"]).abs().max() > 1.0  # the mode matters
    for key, value in module.state_dict().items():
        assert torch.equal(value, before[key]), key


def test_running_statistics_evaluation_is_one_override() -> None:
    module = _mscvp_module("model.test_batchnorm=running")
    batch = _two_sample_batch()
    with torch.no_grad():
        torch.testing.assert_close(module.evaluate(batch)["depth"], module(batch)["depth"])  # type: ignore[arg-type]


def test_validation_step_normalises_as_the_test_step() -> None:
    """Validation metrics are computed with the evaluation BatchNorm mode, not the running statistics."""
    module = _mscvp_module()
    batch = _two_sample_batch()
    with torch.no_grad():
        expected = module.evaluate(batch)["depth"]  # type: ignore[arg-type]
    seen: list[torch.Tensor] = []
    module.val_metrics.update = lambda depth, *rest: seen.append(depth)  # type: ignore[method-assign]
    module.log = lambda *args, **kwargs: None  # type: ignore[method-assign]
    batch["depth"] = torch.full((2, 32, 40), 600.0)
    batch["mask"] = torch.ones(2, 32, 40, dtype=torch.bool)
    with torch.no_grad():
        module.validation_step(batch, 0)  # type: ignore[arg-type]
    torch.testing.assert_close(seen[0], expected)
