"""Loss terms and recipes, checked against first-principles computations and the official fixture."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import pytest
import torch
import torch.nn.functional as F
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from mscvp_lit.compat.loss import official_term_name
from mscvp_lit.losses import (
    CVPLoss,
    NonFiniteLossWarning,
    PaperLoss,
    ReleasedLoss,
    confidence_loss,
    confidence_loss_released,
    downsample_gt,
    focal_weight,
    resolve_level_weights,
    smooth_l1_masked,
    stereo_focal_loss,
    stereo_focal_loss_released,
    unimodal_target,
)
from mscvp_lit.types import LevelOutput, NetworkOutput

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(__file__).resolve().parents[2] / "shared"
MSCVP_TRAIN_FIXTURE = SHARED / "fixtures" / "official" / "mscvp_mvsnet_train.pt"


# ---------------------------------------------------------------------------------------------
# hand-built network outputs


def reference_smooth_l1(est: torch.Tensor, gt: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Smooth L1 with beta 1 written out: 0.5 d^2 for |d| < 1, |d| - 0.5 otherwise; mean over valid."""
    d = (est - gt)[valid].abs()
    return torch.where(d < 1.0, 0.5 * d * d, d - 0.5).mean()


def make_case(
    dtype: torch.dtype = torch.float64,
    batch: int = 2,
    size: tuple[int, int] = (16, 20),
    num_levels: int = 3,
    auf_stage: int | None = 1,
    band_halfwidth: float = 30.0,
    alpha_c: float = 1.2,
    beta_c: float = 2.5,
    seed: int = 0,
) -> dict:
    """A NetworkOutput with plausible contents, its ground truth and the leaf tensors that feed it.

    Levels are coarsest first (stage s is downsampled by 2**(num_levels - 1 - s)), as the network
    returns them. The AUF level has 32 per-pixel hypotheses spanning gt +- band_halfwidth (shifted per pixel),
    ``auf_sigma = 5 * (alpha_c * (1 - f) + beta_c)`` from learnable scalars, ``prob = softmax(logits)``.
    """
    gen = torch.Generator().manual_seed(seed)
    height, width = size
    depth_gt = 500.0 + 400.0 * torch.rand(batch, height, width, generator=gen, dtype=dtype)
    depth_gt[:, : height // 4, -width // 4 :] = 0.0  # unknown depth
    depth_gt[0, -1, 0] = 400.0  # valid for gt > 0, invalid for gt > 425
    mask = torch.ones(batch, height, width, dtype=torch.bool)
    mask[:, -2:, -3:] = False
    leaves: dict[str, torch.Tensor] = {
        "alpha_c": torch.tensor(alpha_c, dtype=dtype, requires_grad=True),
        "beta_c": torch.tensor(beta_c, dtype=dtype, requires_grad=True),
    }
    levels: list[LevelOutput] = []
    for index in range(num_levels):
        factor = 2 ** (num_levels - 1 - index)
        h, w = height // factor, width // factor
        gt_level = depth_gt[:, ::factor, ::factor]
        num_hyp = 32 if index == auf_stage else 8
        depth = (
            gt_level.clamp_min(500.0) + 20.0 * torch.randn(batch, h, w, generator=gen, dtype=dtype)
        ).requires_grad_()
        logits = torch.randn(batch, num_hyp, h, w, generator=gen, dtype=dtype).requires_grad_()
        shift = band_halfwidth * (torch.rand(batch, 1, h, w, generator=gen, dtype=dtype) - 0.5)
        offsets = torch.linspace(-band_halfwidth, band_halfwidth, num_hyp, dtype=dtype).view(1, -1, 1, 1)
        hypotheses = (gt_level.clamp_min(500.0).unsqueeze(1) + offsets + shift).requires_grad_()
        level: LevelOutput = {
            "depth": depth,
            "hypotheses": hypotheses,
            "prob": torch.softmax(logits, dim=1),
            "logits": logits,
            "strategy": "dhs2" if index == auf_stage else "dhs3",
        }
        leaves[f"depth{index}"], leaves[f"logits{index}"], leaves[f"hypotheses{index}"] = (
            depth,
            logits,
            hypotheses,
        )
        if index == auf_stage:
            raw = torch.randn(batch, h, w, generator=gen, dtype=dtype).requires_grad_()
            confidence = torch.sigmoid(raw)
            level["auf_confidence"] = confidence
            level["auf_sigma"] = (leaves["alpha_c"] * (1 - confidence) + leaves["beta_c"]) * 5.0
            leaves["confidence_raw"] = raw
        levels.append(level)
    output: NetworkOutput = {
        "depth": levels[-1]["depth"],
        "confidence": torch.rand(batch, height, width),
        "levels": levels,
    }
    return {"output": output, "depth_gt": depth_gt, "mask": mask, "leaves": leaves}


# ---------------------------------------------------------------------------------------------
# terms


def test_unimodal_target_sums_to_one_and_peaks_at_truth() -> None:
    hypotheses = torch.linspace(500.0, 600.0, 21).view(1, 21, 1, 1).expand(2, 21, 3, 4).contiguous()
    depth_gt = torch.tensor([512.0, 537.0, 598.0, 555.0]).view(1, 1, 4).expand(2, 3, 4).contiguous()
    sigma = torch.full((2, 3, 4), 4.0)
    target = unimodal_target(hypotheses, depth_gt, sigma)
    assert target.shape == hypotheses.shape
    torch.testing.assert_close(target.sum(dim=1), torch.ones(2, 3, 4))
    nearest = (hypotheses - depth_gt.unsqueeze(1)).abs().argmin(dim=1)
    assert torch.equal(target.argmax(dim=1), nearest)
    # the Laplacian shape written out at one pixel
    h, d = hypotheses[0, :, 0, 1].double(), 537.0
    expected = torch.exp(-(h - d).abs() / 4.0) / torch.exp(-(h - d).abs() / 4.0).sum()
    torch.testing.assert_close(target[0, :, 0, 1].double(), expected, rtol=1e-5, atol=1e-7)


def test_unimodal_target_rejects_mismatched_sigma() -> None:
    with pytest.raises(ValueError, match="sigma"):
        unimodal_target(torch.zeros(1, 4, 3, 3), torch.zeros(1, 3, 3), torch.ones(1, 1, 3, 3))


def test_smooth_l1_masked_equals_hand_computation() -> None:
    est = torch.tensor([[[1.0, 2.5, 10.0], [4.0, 0.0, 7.0]]], requires_grad=True)
    gt = torch.tensor([[[1.5, 0.5, 13.0], [4.2, 100.0, 7.0]]])
    mask = torch.tensor([[[True, True, True], [True, False, True]]])
    # |d| = 0.5, 2.0, 3.0, 0.2, (masked), 0.0 -> 0.125, 1.5, 2.5, 0.02, 0.0
    expected = (0.125 + 1.5 + 2.5 + 0.02 + 0.0) / 5
    value = smooth_l1_masked(est, gt, mask)
    assert value.item() == pytest.approx(expected, rel=1e-6)
    value.backward()
    assert est.grad is not None and est.grad[0, 1, 1] == 0.0
    # dL/d est = clamp(d, -1, 1) / N
    assert est.grad[0, 0, 0].item() == pytest.approx(-0.5 / 5)
    assert est.grad[0, 0, 2].item() == pytest.approx(-1.0 / 5)


def test_smooth_l1_masked_without_valid_pixels_is_zero_and_differentiable() -> None:
    est = torch.full((1, 2, 2), 5.0, requires_grad=True)
    value = smooth_l1_masked(est, torch.zeros(1, 2, 2), torch.zeros(1, 2, 2, dtype=torch.bool))
    assert value.item() == 0.0
    value.backward()
    assert torch.equal(est.grad, torch.zeros(1, 2, 2))


def test_focal_loss_is_cross_entropy_at_gamma_zero() -> None:
    gen = torch.Generator().manual_seed(1)
    logits = 3.0 * torch.randn(2, 16, 5, 6, generator=gen)
    target = torch.softmax(2.0 * torch.randn(2, 16, 5, 6, generator=gen), dim=1)
    mask = torch.rand(2, 5, 6, generator=gen) > 0.3
    cross_entropy = F.cross_entropy(logits, target, reduction="none")  # [B,h,w], soft targets
    stable = stereo_focal_loss(F.log_softmax(logits, dim=1), target, mask, gamma=0.0)
    torch.testing.assert_close(stable, cross_entropy[mask].mean())
    # the released form: log_softmax of its first argument, mean over all pixels with invalid ones zeroed
    code = stereo_focal_loss_released(logits, target, mask, gamma=0.0)
    torch.testing.assert_close(code, (cross_entropy * mask).mean())


def test_stable_focal_weight_is_finite_where_code_weight_overflows() -> None:
    target = torch.cat([torch.linspace(0.0, 0.99, 100), torch.tensor([0.999, 0.9999999, 1.0])])
    code_weight = (1.0 - target).pow(-50.0)
    assert not torch.isfinite(code_weight).all()  # the released weight does overflow here
    cap = 1.0e4
    stable = focal_weight(target, 50.0, max_weight=cap)
    assert torch.isfinite(stable).all()
    below_cap = code_weight <= cap
    assert below_cap.sum() > 10 and (~below_cap).sum() > 10
    torch.testing.assert_close(stable[below_cap], code_weight[below_cap], rtol=1e-5, atol=0.0)
    torch.testing.assert_close(stable[~below_cap], torch.full_like(stable[~below_cap], cap))
    # with a cap near float32's range the stable weight is the released one wherever that is below it
    uncapped = focal_weight(target, 50.0, max_weight=1.0e38)
    representable = code_weight <= 1.0e38
    assert (representable & ~below_cap).sum() > 5
    torch.testing.assert_close(uncapped[representable], code_weight[representable], rtol=1e-5, atol=0.0)
    assert torch.isfinite(uncapped).all()
    # a cap beyond float32's range still cannot produce inf
    assert torch.isfinite(focal_weight(target, 50.0, max_weight=1.0e300)).all()


@pytest.mark.parametrize("gamma", [0.0, 1.0, 5.0, 50.0, 1.0e3, 1.0e30, -3.0])
def test_stable_focal_weight_finite_for_any_gamma(gamma: float) -> None:
    target = torch.tensor([0.0, 1e-30, 0.5, 0.9, 1.0 - 1e-7, 1.0], requires_grad=True)
    weight = focal_weight(target, gamma)
    assert torch.isfinite(weight).all()
    weight.sum().backward()
    assert torch.isfinite(target.grad).all()
    if gamma == 0.0:
        assert torch.equal(weight, torch.ones_like(weight))


def test_focal_weight_rejects_bad_parameters() -> None:
    with pytest.raises(ValueError, match="max_weight"):
        focal_weight(torch.zeros(3), 5.0, max_weight=0.5)
    with pytest.raises(ValueError, match="gamma"):
        focal_weight(torch.zeros(3), 1.0e40)  # not representable in float32
    with pytest.raises(ValueError, match="gamma"):
        focal_weight(torch.zeros(3), math.nan)


def test_confidence_losses() -> None:
    f = torch.tensor([[[0.0, 0.25], [0.5, 1.0]]], requires_grad=True)
    mask = torch.tensor([[[False, True], [True, True]]])
    code = confidence_loss_released(f)
    expected_code = sum(math.log1p(math.exp(-v)) for v in (0.0, 0.25, 0.5, 1.0)) / 4
    assert code.item() == pytest.approx(expected_code, rel=1e-6)
    stable = confidence_loss(f, mask)
    assert stable.item() == pytest.approx((-math.log(0.25) - math.log(0.5) - 0.0) / 3, rel=1e-6)
    unmasked = confidence_loss(f)  # f = 0 is clamped at the smallest normal float: finite
    assert math.isfinite(unmasked.item()) and unmasked.item() > 20.0
    (code + stable + unmasked).backward()
    assert torch.isfinite(f.grad).all()


# ---------------------------------------------------------------------------------------------
# levels


def test_downsample_gt_exact_halving_is_strided_slicing() -> None:
    depth = torch.rand(2, 32, 40)
    mask = torch.rand(2, 32, 40) > 0.5
    for i in range(4):
        down, down_mask = downsample_gt(depth, mask, (32 // 2**i, 40 // 2**i))
        assert torch.equal(down, depth[:, :: 2**i, :: 2**i])
        assert torch.equal(down_mask, mask[:, :: 2**i, :: 2**i])


@pytest.mark.parametrize(
    ("source", "target"), [((75, 100), (37, 50)), ((150, 200), (75, 100)), ((37, 50), (18, 25))]
)
def test_downsample_gt_odd_sizes_follow_nearest_interpolation(
    source: tuple[int, int], target: tuple[int, int]
) -> None:
    depth = torch.rand(1, *source)
    mask = depth > 0.3
    down, down_mask = downsample_gt(depth, mask, target)
    expected = F.interpolate(depth[None], size=target, mode="nearest")[0]
    assert torch.equal(down, expected)
    assert torch.equal(down_mask, expected > 0.3)


def test_resolve_level_weights_needs_one_weight_per_level() -> None:
    assert resolve_level_weights([0.5, 1.0, 2.0], 3) == [0.5, 1.0, 2.0]
    assert resolve_level_weights(None, 4) == [1.0] * 4
    # never cut or extended: which weight belongs to which level would be a guess
    for weights, levels in (([0.5, 1.0, 2.0], 5), ([0.5, 1.0, 2.0, 2.0], 3), ([], 3)):
        with pytest.raises(
            ValueError, match=rf"level_weights has {len(weights)} entries .* trains {levels} levels"
        ):
            resolve_level_weights(weights, levels)


# ---------------------------------------------------------------------------------------------
# recipes against direct computations


def test_cvp_loss_matches_direct_computation() -> None:
    case = make_case(auf_stage=None)
    terms = CVPLoss(gt_pyramid="nearest")(case["output"], case["depth_gt"], case["mask"])
    expected_total = 0.0
    levels = case["output"]["levels"]
    for i, level in enumerate(levels):
        f = 2 ** (len(levels) - 1 - i)
        gt = case["depth_gt"][:, ::f, ::f]
        valid = case["mask"][:, ::f, ::f] & (gt > 425.0)
        expected = reference_smooth_l1(level["depth"], gt, valid)
        torch.testing.assert_close(terms[f"stage{i}_sl1"], expected, rtol=1e-12, atol=0.0)
        expected_total = expected_total + expected
    torch.testing.assert_close(terms["total"], expected_total, rtol=1e-12, atol=0.0)
    assert set(terms) == {"total", "stage0_sl1", "stage1_sl1", "stage2_sl1"}
    # the 400 mm pixel (finest level) is valid for gt > 0 but not for gt > 425
    assert (
        CVPLoss(min_depth=0.0)(case["output"], case["depth_gt"], case["mask"])["stage2_sl1"]
        != terms["stage2_sl1"]
    )


def _direct_code_loss(case: dict, gamma: float) -> dict[str, torch.Tensor]:
    """The released recipe written out from its definition (paper "Loss Function"; train_final.py)."""
    levels, depth_gt, mask = case["output"]["levels"], case["depth_gt"], case["mask"]
    weights = [0.5, 1.0, 2.0]  # coarsest first
    result: dict[str, torch.Tensor] = {}
    total = torch.zeros((), dtype=depth_gt.dtype)
    for i, level in enumerate(levels):
        f = 2 ** (len(levels) - 1 - i)
        gt = depth_gt[:, ::f, ::f]
        valid = mask[:, ::f, ::f] & (gt > 0.0)
        sl1 = reference_smooth_l1(level["depth"], gt, valid)
        result[f"stage{i}_sl1"] = sl1
        if "auf_sigma" not in level:
            total = total + weights[i] * sl1
            continue
        distance = (level["hypotheses"] - (gt * valid).unsqueeze(1)).abs()
        scaled = torch.exp(-distance / level["auf_sigma"].unsqueeze(1))
        p_gt = scaled / scaled.sum(dim=1, keepdim=True) * valid.unsqueeze(1) + 1e-40
        prob = level["prob"]
        log_double_softmax = prob - torch.log(torch.exp(prob).sum(dim=1, keepdim=True))
        per_pixel = -(p_gt * log_double_softmax * (1.0 - p_gt) ** (-gamma)).sum(dim=1) * valid
        focal = per_pixel.mean()
        f = level["auf_confidence"]
        conf = torch.log(1.0 + torch.exp(-f)).mean()
        result[f"stage{i}_focal"], result[f"stage{i}_confidence"] = focal, conf
        total = total + weights[i] * (focal + sl1 + 80.0 * conf)
    result["total"] = total
    return result


@pytest.mark.parametrize("gamma", [0.0, 5.0, 50.0])
def test_code_loss_matches_direct_computation(gamma: float) -> None:
    case = make_case(band_halfwidth=40.0)
    terms = ReleasedLoss(focal_gamma=gamma, gt_pyramid="nearest")(
        case["output"], case["depth_gt"], case["mask"]
    )
    expected = _direct_code_loss(case, gamma)
    assert set(terms) == set(expected)
    for name, value in expected.items():
        assert torch.isfinite(value), name
        torch.testing.assert_close(terms[name], value, rtol=1e-10, atol=0.0, msg=name)


def _direct_paper_loss(case: dict, gamma: float, cap: float) -> torch.Tensor:
    levels, depth_gt, mask = case["output"]["levels"], case["depth_gt"], case["mask"]
    weights = [0.5, 1.0, 2.0]  # coarsest first
    total = torch.zeros((), dtype=depth_gt.dtype)
    for i, level in enumerate(levels):
        f = 2 ** (len(levels) - 1 - i)
        gt = depth_gt[:, ::f, ::f]
        valid = mask[:, ::f, ::f] & (gt > 0.0)
        total = total + weights[i] * reference_smooth_l1(level["depth"], gt, valid)
        if "auf_sigma" not in level:
            continue
        distance = (level["hypotheses"] - gt.unsqueeze(1)).abs()
        # the spread is at least one hypothesis interval (the band is evenly spaced)
        spacing = (level["hypotheses"][:, -1] - level["hypotheses"][:, 0]) / (
            level["hypotheses"].shape[1] - 1
        )
        sigma = torch.maximum(level["auf_sigma"], spacing)
        scaled = torch.exp(-distance / sigma.unsqueeze(1))
        p_gt = scaled / scaled.sum(dim=1, keepdim=True)
        weight = torch.minimum((1.0 - p_gt) ** (-gamma), torch.tensor(cap, dtype=p_gt.dtype))
        log_prob = torch.log(level["prob"])  # the network's single softmax
        focal = (-(weight * p_gt * log_prob).sum(dim=1))[valid].mean()
        conf = (-torch.log(level["auf_confidence"]))[valid].mean()
        total = total + 10.0 * focal + 80.0 * conf
    return total


@pytest.mark.parametrize(("gamma", "halfwidth"), [(0.0, 40.0), (5.0, 40.0), (50.0, 40.0), (50.0, 400.0)])
def test_paper_loss_matches_direct_computation(gamma: float, halfwidth: float) -> None:
    # halfwidth 400 mm: spacing 26 mm > sigma (12.5 .. 18.5), so the spread is the spacing
    case = make_case(band_halfwidth=halfwidth)
    terms = PaperLoss(focal_gamma=gamma)(case["output"], case["depth_gt"], case["mask"])
    expected = _direct_paper_loss(case, gamma, cap=1.0e4)
    torch.testing.assert_close(terms["total"], expected, rtol=1e-9, atol=0.0)
    assert set(terms) == {
        "total",
        "stage0_sl1",
        "stage1_sl1",
        "stage2_sl1",
        "stage1_focal",
        "stage1_confidence",
    }


@pytest.mark.parametrize("recipe", [ReleasedLoss, PaperLoss])
def test_gradients_reach_auf_outputs_and_their_scalars(recipe: type) -> None:
    case = make_case(dtype=torch.float32, band_halfwidth=40.0)
    level = case["output"]["levels"][1]
    level["auf_confidence"].retain_grad()
    level["auf_sigma"].retain_grad()
    recipe()(case["output"], case["depth_gt"], case["mask"])["total"].backward()
    leaves = case["leaves"]
    for tensor in (level["auf_confidence"].grad, level["auf_sigma"].grad):
        assert tensor is not None and torch.isfinite(tensor).all() and tensor.abs().sum() > 0
    for name in (
        "alpha_c",
        "beta_c",
        "confidence_raw",
        "logits1",
        "hypotheses1",
        "depth0",
        "depth2",
    ):  # stages
        grad = leaves[name].grad
        assert grad is not None and torch.isfinite(grad).all() and grad.abs().sum() > 0, name


@pytest.mark.parametrize("gamma", [0.0, 5.0, 50.0, 500.0])
def test_paper_loss_finite_where_code_loss_overflows(gamma: float) -> None:
    """A random-start situation: a 2 m wide band of hypotheses and sigma ~ 10 mm, so p_gt ~ 1."""
    case = make_case(dtype=torch.float32, band_halfwidth=1000.0, alpha_c=1.0, beta_c=1.0)
    terms = PaperLoss(focal_gamma=gamma)(case["output"], case["depth_gt"], case["mask"])
    assert all(torch.isfinite(v) for v in terms.values())
    terms["total"].backward()
    for name, leaf in case["leaves"].items():
        assert leaf.grad is None or torch.isfinite(leaf.grad).all(), name
    if gamma == 50.0:
        with pytest.warns(NonFiniteLossWarning):
            code_terms = ReleasedLoss()(case["output"], case["depth_gt"], case["mask"])
        assert torch.isinf(code_terms["stage1_focal"])


def test_paper_target_spread_is_at_least_one_hypothesis_interval() -> None:
    """Hypotheses 64.5 mm apart and an AUF spread of 5..10 mm (a metres-deep scene early in training):
    without the floor the target is one-hot and the focal term is the weight cap times the
    cross-entropy; with it the focal weight stays far below the cap."""
    case = make_case(dtype=torch.float32, band_halfwidth=1000.0, alpha_c=1.0, beta_c=1.0)
    args = (case["output"], case["depth_gt"], case["mask"])
    level = case["output"]["levels"][1]
    unfloored = PaperLoss(min_sigma_intervals=0.0)
    floored = PaperLoss()
    cross_entropy = PaperLoss(focal_gamma=0.0, min_sigma_intervals=0.0)(*args)["stage1_focal"]
    assert unfloored(*args)["stage1_focal"] > 0.5e4 * cross_entropy
    sigma = floored.target_spread(level, level["hypotheses"])
    spacing = 2000.0 / 31
    assert torch.allclose(sigma, torch.full_like(sigma, spacing), rtol=1e-5)
    assert torch.equal(unfloored.target_spread(level, level["hypotheses"]), level["auf_sigma"])
    target = unimodal_target(level["hypotheses"], case["depth_gt"][:, ::2, ::2], sigma)
    assert focal_weight(target, 5.0).max() < 100.0
    assert floored(*args)["stage1_focal"] < 50.0 * cross_entropy
    with pytest.raises(ValueError, match="min_sigma_intervals must be >= 0"):
        PaperLoss(min_sigma_intervals=-1.0)


def test_code_loss_warns_once_naming_the_term() -> None:
    case = make_case(dtype=torch.float32, band_halfwidth=1000.0, alpha_c=1.0, beta_c=1.0)
    loss = ReleasedLoss()
    with pytest.warns(NonFiniteLossWarning, match=r"stage1_focal=inf") as record:
        loss(case["output"], case["depth_gt"], case["mask"])
    assert len([w for w in record if issubclass(w.category, NonFiniteLossWarning)]) == 1
    assert "stage0_sl1" not in str(record[0].message)
    with warnings.catch_warnings():
        warnings.simplefilter("error", NonFiniteLossWarning)
        terms = loss(case["output"], case["depth_gt"], case["mask"])  # once per instance
    assert torch.isinf(terms["total"])
    # a finite case does not warn
    finite_case = make_case(dtype=torch.float32, band_halfwidth=40.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", NonFiniteLossWarning)
        ReleasedLoss()(finite_case["output"], finite_case["depth_gt"], finite_case["mask"])


def test_levels_without_auf_get_regression_only_and_every_level_its_own_weight() -> None:
    case = make_case(num_levels=4, size=(32, 40), auf_stage=2)
    terms = PaperLoss(level_weights=[0.5, 1.0, 2.0, 3.0])(case["output"], case["depth_gt"], case["mask"])
    assert {"stage2_focal", "stage2_confidence"} <= set(terms) and "stage1_focal" not in terms
    expected = (
        0.5 * terms["stage0_sl1"]
        + 1.0 * terms["stage1_sl1"]
        + 2.0 * terms["stage2_sl1"]
        + 3.0 * terms["stage3_sl1"]
        + 10.0 * terms["stage2_focal"]
        + 80.0 * terms["stage2_confidence"]
    )
    torch.testing.assert_close(terms["total"], expected, rtol=1e-12, atol=0.0)
    with pytest.raises(ValueError, match=r"level_weights has 3 entries .* trains 4 levels"):
        PaperLoss()(case["output"], case["depth_gt"], case["mask"])
    no_auf = make_case(auf_stage=None)
    terms = ReleasedLoss()(no_auf["output"], no_auf["depth_gt"], no_auf["mask"])
    assert set(terms) == {"total", "stage0_sl1", "stage1_sl1", "stage2_sl1"}


def test_recipes_reject_inconsistent_inputs() -> None:
    case = make_case()
    with pytest.raises(ValueError, match="mask"):
        PaperLoss()(case["output"], case["depth_gt"], case["mask"].float())
    del case["output"]["levels"][1]["auf_sigma"]
    with pytest.raises(ValueError, match="level 1 has auf_confidence but not auf_sigma"):
        ReleasedLoss()(case["output"], case["depth_gt"], case["mask"])
    case = make_case()
    case["output"]["levels"][1]["auf_sigma"] = case["output"]["levels"][1]["auf_sigma"].unsqueeze(1)
    with pytest.raises(ValueError, match="auf_sigma must be"):
        PaperLoss()(case["output"], case["depth_gt"], case["mask"])


# ---------------------------------------------------------------------------------------------
# configs


@pytest.mark.parametrize(
    ("name", "cls"), [("paper", PaperLoss), ("released", ReleasedLoss), ("cvp", CVPLoss)]
)
def test_loss_configs_instantiate(name: str, cls: type) -> None:
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        cfg = compose(overrides=[f"+model/loss={name}"])
    loss = instantiate(cfg.model.loss)
    assert type(loss) is cls
    case = make_case(dtype=torch.float32)
    assert torch.isfinite(loss(case["output"], case["depth_gt"], case["mask"])["total"])


# ---------------------------------------------------------------------------------------------
# official fixture


@pytest.fixture(scope="module")
def mscvp_train_fixture() -> dict:
    if not MSCVP_TRAIN_FIXTURE.is_file():
        pytest.skip(f"{MSCVP_TRAIN_FIXTURE} not present")
    return torch.load(MSCVP_TRAIN_FIXTURE, weights_only=True)


def test_code_loss_reproduces_official_terms_from_stored_outputs(mscvp_train_fixture: dict) -> None:
    """Level-0/1/2 smooth L1 and the confidence term from the stored official outputs; the focal term
    needs the level-1 probabilities, which the train fixture does not store, so the total is checked
    with the official focal value put in its place."""
    fx = mscvp_train_fixture
    depth_est, gt_list = fx["outputs"]["depth_est_list"], fx["depth_gt_list"]
    confidence = fx["outputs"]["confidences"][0][:, 0]
    sigma = (torch.tensor([1.2]) * (1 - confidence) + torch.tensor([2.5])) * 5  # the fixture's scalars
    depth_gt = gt_list[0]
    mask = torch.ones_like(depth_gt, dtype=torch.bool)
    for i in range(3):
        down, _ = downsample_gt(depth_gt, mask, tuple(gt_list[i].shape[-2:]))
        assert torch.equal(down, gt_list[i])
    first_plane = fx["outputs"]["depth_index_first"]
    hypotheses = first_plane.unsqueeze(1) + 2.0 * torch.arange(32.0).view(1, 32, 1, 1)
    logits = torch.randn(1, 32, *first_plane.shape[-2:], generator=torch.Generator().manual_seed(0))
    levels: list[LevelOutput] = [
        {
            "depth": d,
            "hypotheses": d.unsqueeze(1),
            "prob": torch.ones_like(d).unsqueeze(1),
            "logits": d.unsqueeze(1),
            "strategy": "dhs3",
        }
        for d in depth_est
    ]
    levels[1] = {
        "depth": depth_est[1], "hypotheses": hypotheses, "prob": torch.softmax(logits, dim=1), "logits": logits,
        "strategy": "dhs2", "auf_confidence": confidence, "auf_sigma": sigma,
    }  # fmt: skip
    output: NetworkOutput = {
        "depth": depth_est[0],
        "confidence": torch.zeros_like(depth_gt),
        "levels": levels[::-1],  # the official lists are finest first, the project's coarsest first
    }
    # the fixture's ground-truth levels are strided slices of level 0 (checked above): nearest
    terms = {
        official_term_name(k, 3): v
        for k, v in ReleasedLoss(gt_pyramid="nearest")(output, depth_gt, mask).items()
    }
    official = fx["loss_terms"]
    for name in ("level0_sl1", "level1_sl1", "level2_sl1", "level1_confidence"):
        assert terms[name].item() == pytest.approx(official[name], rel=1e-5), name
    total = terms["total"] - terms["level1_focal"] + official["level1_focal"]
    assert total.item() == pytest.approx(fx["loss"].item(), rel=1e-5)


# ---------------------------------------------------------------------------------------------
# the real network


def test_paper_loss_on_random_network_output_is_finite_and_backpropagates() -> None:
    network_module = pytest.importorskip("mscvp_lit.models.network")
    net_config = REPO / "conf" / "model" / "net" / "mscvp.yaml"
    if not net_config.is_file():
        pytest.skip(f"{net_config} not present")
    torch.manual_seed(0)
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        cfg = compose(overrides=["+model/net=mscvp"])
    net = instantiate(cfg.model.net)
    assert isinstance(net, network_module.PyramidMVSNet)
    net.train()
    batch, views, height, width = 1, 3, 64, 80
    images = torch.rand(batch, views, 3, height, width)
    intrinsics = torch.tensor([[80.0, 0.0, 40.0], [0.0, 80.0, 32.0], [0.0, 0.0, 1.0]]).expand(
        batch, views, 3, 3
    )
    extrinsics = torch.eye(4).repeat(batch, views, 1, 1)
    extrinsics[:, 1, 0, 3] = -20.0  # source cameras shifted along x by 20 and 40 units
    extrinsics[:, 2, 0, 3] = -40.0
    depth_min = torch.full((batch,), 425.0, dtype=torch.float64)
    depth_max = torch.full((batch,), 1065.0, dtype=torch.float64)
    output = net(images, intrinsics.contiguous(), extrinsics, depth_min, depth_max)
    depth_gt = 425.0 + 640.0 * torch.rand(batch, height, width)
    mask = torch.ones(batch, height, width, dtype=torch.bool)
    with warnings.catch_warnings():
        warnings.simplefilter("error", NonFiniteLossWarning)
        terms = PaperLoss()(output, depth_gt, mask)
    assert any(name.endswith("_focal") for name in terms), "the final model has an AUF level"
    assert all(torch.isfinite(v) for v in terms.values())
    terms["total"].backward()
    grads = [p.grad for p in net.parameters() if p.requires_grad]
    assert any(g is not None and g.abs().sum() > 0 for g in grads)
    assert all(g is None or torch.isfinite(g).all() for g in grads)


def test_cvp_loss_reproduces_the_official_cvp_training_loss() -> None:
    """CVP-MVSNet's training loss from the stored official outputs (2 levels, valid = gt > 425)."""
    path = SHARED / "fixtures" / "official" / "cvp_mvsnet_train.pt"
    if not path.is_file():
        pytest.skip(f"{path} not present")
    fx = torch.load(path, weights_only=True)
    depth_est = fx["outputs"]["depth_est_list"]
    levels: list[LevelOutput] = [
        {"depth": d, "hypotheses": d.unsqueeze(1), "prob": torch.ones_like(d).unsqueeze(1), "logits": d.unsqueeze(1),
         "strategy": "dhs3"}
        for d in depth_est
    ]  # fmt: skip
    output: NetworkOutput = {
        "depth": depth_est[0],
        "confidence": torch.zeros_like(depth_est[0]),
        "levels": levels[::-1],  # coarsest first
    }
    depth_gt = fx["depth_gt_list"][0]  # its finer levels are strided slices of it: nearest
    terms = CVPLoss(gt_pyramid="nearest")(output, depth_gt, torch.ones_like(depth_gt, dtype=torch.bool))
    assert set(terms) == {"total", "stage0_sl1", "stage1_sl1"}
    terms = {official_term_name(k, 2): v for k, v in terms.items()}
    for name, value in fx["loss_terms"].items():
        assert terms[name].item() == pytest.approx(value, rel=1e-5), name
    assert terms["total"].item() == pytest.approx(fx["loss"].item(), rel=1e-5)


# official module prefix -> this network's module prefix; parameters are matched in order within a module
OFFICIAL_MSCVP_MODULES = {
    "featurePyramid.": "feature.",
    "cost_reg_longrange.": "regularizers.long_range.",
    "cost_reg_refine.": "regularizers.refine.",
    "conf_est_net_stage2.": "auf.head.",
}
OFFICIAL_MSCVP_SCALARS = {
    "gamma_s2": "plan.levels.1.strategy.gamma",
    "beta_s2": "plan.levels.1.strategy.beta",
    "confidence_gamma": "auf.alpha_c",
    "confidence_beta": "auf.beta_c",
}


@pytest.mark.slow
def test_code_loss_replays_the_official_training_loss(mscvp_train_fixture: dict) -> None:
    """The official weights in the faithful network, one train-mode forward, ReleasedLoss: the official
    loss and every term within 1e-5 relative."""
    pytest.importorskip("mscvp_lit.models.network")
    weights_file = MSCVP_TRAIN_FIXTURE.with_name("mscvp_mvsnet_weights.pt")
    official = torch.load(weights_file, weights_only=True)["state_dict"]
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        cfg = compose(overrides=["+model/net=mscvp_official"])
    net = instantiate(cfg.model.net)
    own = net.state_dict()
    converted = {}
    for official_prefix, own_prefix in OFFICIAL_MSCVP_MODULES.items():
        official_keys = [k for k in official if k.startswith(official_prefix)]
        own_keys = [k for k in own if k.startswith(own_prefix)]
        assert len(official_keys) == len(own_keys), (official_prefix, own_prefix)
        for official_key, own_key in zip(official_keys, own_keys):
            assert official[official_key].shape == own[own_key].shape, (official_key, own_key)
            converted[own_key] = official[official_key]
    for official_key, own_key in OFFICIAL_MSCVP_SCALARS.items():
        converted[own_key] = official[official_key].reshape(own[own_key].shape)
    net.load_state_dict(converted, strict=True)
    net.train()
    inputs = mscvp_train_fixture["inputs"]
    output = net(
        torch.cat([inputs["ref_img"][:, None], inputs["src_imgs"]], dim=1),
        torch.cat([inputs["ref_in"][:, None], inputs["src_in"]], dim=1),
        torch.cat([inputs["ref_ex"][:, None], inputs["src_ex"]], dim=1),
        inputs["depth_min"],
        inputs["depth_max"],
    )
    depth_gt = mscvp_train_fixture["depth_gt_list"][0]
    terms = ReleasedLoss(gt_pyramid="nearest")(output, depth_gt, torch.ones_like(depth_gt, dtype=torch.bool))
    terms = {official_term_name(k, 3): v for k, v in terms.items()}
    assert terms["total"].item() == pytest.approx(mscvp_train_fixture["loss"].item(), rel=1e-5)
    for name in ("level0_sl1", "level1_focal", "level1_sl1", "level1_confidence", "level2_sl1"):
        assert terms[name].item() == pytest.approx(mscvp_train_fixture["loss_terms"][name], rel=1e-5), name
