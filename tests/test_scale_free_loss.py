"""ScaleFreeLoss: invariant to the depth unit, finite on degenerate outputs, and a gradient that does
not vanish on a confidently wrong softmax (which the paper's regression alone loses)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from mscvp_lit.losses import PaperLoss, ScaleFreeLoss
from mscvp_lit.types import LevelOutput, NetworkOutput

REPO = Path(__file__).resolve().parents[1]


def make_output(
    scale: float = 1.0, seed: int = 0, logit_scale: float = 1.0, degenerate: bool = False
) -> tuple[NetworkOutput, torch.Tensor, torch.Tensor]:
    """A 3-level output (coarsest: 48 full-range planes; then bands of 16 and 8 hypotheses, the middle
    level with AUF outputs), its ground truth and mask; every depth is multiplied by ``scale``."""
    gen = torch.Generator().manual_seed(seed)
    batch, height, width = 2, 16, 24
    near, far = torch.tensor([900.0, 1500.0]), torch.tensor([4000.0, 7000.0])
    depth_gt = near.view(-1, 1, 1) + (far - near).view(-1, 1, 1) * torch.rand(
        batch, height, width, generator=gen, dtype=torch.float64
    )
    mask = torch.rand(batch, height, width, generator=gen) > 0.2
    levels: list[LevelOutput] = []
    for index, (num, factor) in enumerate(((48, 4), (16, 2), (8, 1))):
        h, w = height // factor, width // factor
        gt = depth_gt[:, ::factor, ::factor]
        if index == 0:
            steps = torch.linspace(0, 1, num, dtype=torch.float64).view(1, -1, 1, 1)
            hyps = near.view(-1, 1, 1, 1) + (far - near).view(-1, 1, 1, 1) * steps
            hyps = hyps.expand(batch, num, h, w)
        else:
            centre = gt + 300.0 * torch.randn(batch, h, w, generator=gen, dtype=torch.float64)
            half = 0.0 if degenerate else 400.0 / index
            offsets = torch.linspace(-half, half, num, dtype=torch.float64).view(1, -1, 1, 1)
            hyps = centre.unsqueeze(1) + offsets
        logits = logit_scale * torch.randn(batch, num, h, w, generator=gen, dtype=torch.float64)
        logits.requires_grad_()
        prob = torch.softmax(logits, dim=1)
        hyps = (hyps * scale).contiguous()
        level: LevelOutput = {
            "depth": (prob * hyps).sum(1),
            "hypotheses": hyps,
            "prob": prob,
            "logits": logits,
            "strategy": "test",
        }
        if index == 1:
            confidence = torch.sigmoid(torch.randn(batch, h, w, generator=gen, dtype=torch.float64))
            level["auf_confidence"] = confidence
            level["auf_sigma"] = (13.0 * (1 - confidence) + 9.0) * scale
        levels.append(level)
    output: NetworkOutput = {
        "depth": levels[-1]["depth"],
        "confidence": levels[-1]["prob"][:, 0],
        "levels": levels,
    }
    return output, depth_gt * scale, mask


@pytest.mark.parametrize("k", [1e-3, 0.37, 25.0])
def test_scaling_every_depth_leaves_every_term_unchanged(k: float) -> None:
    output, gt, mask = make_output(scale=1.0)
    scaled, gt_k, mask_k = make_output(scale=k)
    reference = ScaleFreeLoss(auf_reference_sigma=9.0, min_depth=0.0)(output, gt, mask)
    # the AUF head's reference spread is a depth too
    terms = ScaleFreeLoss(auf_reference_sigma=9.0 * k, min_depth=0.0)(scaled, gt_k, mask_k)
    assert set(terms) == set(reference) and {"stage0_class", "stage2_reg", "stage1_confidence"} <= set(terms)
    for name, value in reference.items():
        torch.testing.assert_close(terms[name], value, rtol=1e-9, atol=1e-12, msg=name)
    # the paper's loss is not: its regression is in depth units
    paper, paper_k = PaperLoss()(output, gt, mask), PaperLoss()(scaled, gt_k, mask_k)
    assert not torch.allclose(paper["total"], paper_k["total"], rtol=1e-3)


def test_terms_and_gradients_are_finite_on_degenerate_outputs() -> None:
    # saturated logits (a one-hot softmax) and bands of zero width (all hypotheses equal)
    output, gt, mask = make_output(logit_scale=1e4, degenerate=True)
    terms = ScaleFreeLoss()(output, gt, mask)
    assert all(torch.isfinite(v) for v in terms.values())
    terms["total"].backward()
    for level in output["levels"]:
        assert torch.isfinite(level["logits"].grad).all()
    # no valid pixel at all: every term is 0, not NaN
    empty = ScaleFreeLoss()(make_output()[0], gt, torch.zeros_like(mask))
    assert all(float(v.detach()) == 0.0 for v in empty.values())


def test_classification_keeps_a_gradient_where_the_softmax_is_confidently_wrong() -> None:
    output, gt, mask = make_output(logit_scale=1.0)
    coarse = output["levels"][0]
    # every pixel's coarsest softmax one-hot on the farthest plane, whatever the truth
    logits = torch.full_like(coarse["logits"], -60.0)
    logits[:, -1] = 60.0
    logits = logits.detach().requires_grad_()
    prob = torch.softmax(logits, dim=1)
    coarse.update(logits=logits, prob=prob, depth=(prob * coarse["hypotheses"]).sum(1))
    regression_only = ScaleFreeLoss(lambda_class=0.0, lambda_c=0.0)(output, gt, mask)["total"]
    (regression_grad,) = torch.autograd.grad(regression_only, logits, retain_graph=True)
    full = ScaleFreeLoss()(output, gt, mask)["total"]
    (full_grad,) = torch.autograd.grad(full, logits)
    assert regression_grad.abs().max() < 1e-12  # a saturated softmax passes no regression gradient
    assert full_grad.abs().max() > 1e-3  # p - target does not vanish


def test_a_wider_target_gives_a_wider_optimum() -> None:
    """The cross-entropy's optimum is the target itself: its entropy grows with target_intervals."""
    output, gt, mask = make_output()
    level = output["levels"][2]
    valid = mask
    entropies = []
    for intervals in (0.5, 2.0):
        loss = ScaleFreeLoss(target_intervals=intervals)
        target = loss.target(level, 2, torch.where(valid, gt, 0.0))
        entropies.append(float(-(target * target.clamp_min(1e-30).log()).sum(1).mean()))
    assert entropies[1] > entropies[0] + 0.3


def test_bad_settings_and_a_zero_depth_range_are_refused() -> None:
    with pytest.raises(ValueError, match="target_intervals"):
        ScaleFreeLoss(target_intervals=0.0)
    with pytest.raises(ValueError, match="lambda_class"):
        ScaleFreeLoss(lambda_class=-1.0)
    output, gt, mask = make_output()
    output["levels"][0]["hypotheses"] = torch.ones_like(output["levels"][0]["hypotheses"])
    with pytest.raises(ValueError, match="depth_min < depth_max"):
        ScaleFreeLoss()(output, gt, mask)


def test_the_config_instantiates() -> None:
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        cfg = compose(overrides=["+model/loss=scale_free"])
    loss = instantiate(cfg.model.loss)
    assert type(loss) is ScaleFreeLoss
    output, gt, mask = make_output()
    assert torch.isfinite(loss(output, gt, mask)["total"])
