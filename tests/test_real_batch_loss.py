"""The default model and loss on a real hand-held batch (hololens_mini view 0, sources 3 and 4, 64x96):
finite terms and gradients, a focal term on the scale of a cross-entropy (not the weight cap times it),
and hypothesis bands that are valid and not degenerate."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import hydra
import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from torch.utils.data import default_collate

import mscvp_lit  # noqa: F401  (registers the app's config schema)
from mscvp_lit.config.compose import config_dir
from mscvp_lit.data import BlendedMVSDataModule
from mscvp_lit.losses import focal_weight, unimodal_target
from mscvp_lit.losses.levels import downsample_gt


@pytest.fixture(autouse=True)
def _fresh_hydra() -> Iterator[None]:
    GlobalHydra.instance().clear()
    yield
    GlobalHydra.instance().clear()


def _default_model(*overrides: str) -> torch.nn.Module:
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose("main", overrides=list(overrides))
    return hydra.utils.instantiate(cfg.model)


@pytest.fixture(scope="module")
def hololens_batch(shared_dir: Path) -> dict:
    data = BlendedMVSDataModule(
        root=shared_dir / "data" / "hololens_mini", train_resize=[64, 96], validate="quick", train_views=3
    )
    data.setup("fit")
    assert data.train_dataset is not None
    index = next(i for i, s in enumerate(data.train_dataset.samples) if s.view_ids[0] == 0)
    return default_collate([data.train_dataset[index]])


def test_default_loss_is_finite_and_balanced_on_a_real_batch(hololens_batch: dict) -> None:
    torch.manual_seed(0)
    module = _default_model()
    module.train()
    output = module(hololens_batch)
    terms = module.loss_fn(output, hololens_batch["depth"], hololens_batch["mask"])
    assert all(torch.isfinite(v) for v in terms.values()), terms
    terms["total"].backward()
    for name, param in module.named_parameters():
        assert param.grad is None or torch.isfinite(param.grad).all(), name

    (auf_stage,) = [i for i, level in enumerate(output["levels"]) if "auf_sigma" in level]
    level = output["levels"][auf_stage]
    num_hypotheses = level["hypotheses"].shape[1]
    # the focal term stays on the scale of a cross-entropy over the level's hypotheses (log 32 = 3.5
    # for a uniform estimate): without the spread floor it is the weight cap (1e4) times that
    focal = terms[f"stage{auf_stage}_focal"].item()
    assert focal < 30 * math.log(num_hypotheses), focal
    gt, valid = downsample_gt(
        hololens_batch["depth"], hololens_batch["mask"], tuple(level["depth"].shape[-2:])
    )
    sigma = module.loss_fn.target_spread(level, level["hypotheses"])
    target = unimodal_target(level["hypotheses"].detach(), torch.where(valid, gt, 0.0), sigma.detach())
    capped = (
        focal_weight(target, module.loss_fn.focal_gamma) >= 0.999 * module.loss_fn.max_focal_weight
    ).any(1)
    assert capped[valid].float().mean() < 0.01

    unfloored = _default_model("model.loss.min_sigma_intervals=0").loss_fn
    raw = unfloored(output, hololens_batch["depth"], hololens_batch["mask"])[f"stage{auf_stage}_focal"].item()
    assert raw > 100 * focal  # the released spread on a metres-deep scene: a one-hot target at the cap

    # every band is a set of positive depths inside the view's range
    dmin, dmax = hololens_batch["depth_min"].item(), hololens_batch["depth_max"].item()
    for stage, lv in enumerate(output["levels"]):
        hyps = lv["hypotheses"].detach()
        assert hyps.min() >= dmin - 1e-2 and hyps.max() <= dmax + 1e-2, stage
