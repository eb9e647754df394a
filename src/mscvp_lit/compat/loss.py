"""The official training losses (CVP-MVSNet ``train.py``, MSCVP-MVSNet ``train_final.py``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from torch import Tensor

from mscvp_lit.compat.keys import check_variant
from mscvp_lit.losses import (
    CVPLoss,
    ReleasedLoss,
    confidence_loss_released,
    smooth_l1_masked,
    stereo_focal_loss_released,
    unimodal_target,
)

# train_final.py: level weights finest first, focal exponent, confidence weight
MSCVP_LEVEL_WEIGHTS = (2.0, 1.0, 0.5)
MSCVP_FOCAL_GAMMA = 50.0
MSCVP_CONFIDENCE_WEIGHT = 80.0
# train.py: pixels with ground truth above this depth (mm) are valid
CVP_VALID_DEPTH = 425.0


def official_loss_terms(
    variant: str, outputs: Mapping[str, Any], depth_gt_levels: Sequence[Tensor]
) -> dict[str, Tensor]:
    """Every term of the official loss; ``total`` is what the official script back-propagates.

    Args:
        variant: "cvp_mvsnet" or "mscvp_mvsnet".
        outputs: :class:`OfficialModel` outputs; with ``network_output`` the project's ``CVPLoss`` /
            ``ReleasedLoss`` recipes compute it, otherwise the official keys alone are used.
        depth_gt_levels: list of [B,h,w] ground truth, finest first, 0 = invalid.
    """
    check_variant(variant)
    estimates = outputs["depth_est_list"]
    if len(depth_gt_levels) < len(estimates):
        raise ValueError(f"{len(estimates)} depth levels but only {len(depth_gt_levels)} ground-truth levels")
    network_output = outputs.get("network_output")
    if network_output is not None:
        # the project's released recipes (levels coarsest first), fed with the official per-level
        # ground truth; the terms come back under the official finest-first names
        levels = network_output["levels"]
        gts = [gt.float() for gt in depth_gt_levels[: len(levels)]][::-1]
        if variant == "cvp_mvsnet":
            terms = CVPLoss(min_depth=CVP_VALID_DEPTH).compute(
                levels, [(gt, gt > CVP_VALID_DEPTH) for gt in gts]
            )
        else:
            recipe = ReleasedLoss(
                level_weights=MSCVP_LEVEL_WEIGHTS[::-1],
                focal_gamma=MSCVP_FOCAL_GAMMA,
                lambda_confidence=MSCVP_CONFIDENCE_WEIGHT,
            )
            terms = recipe.compute(levels, [(gt, gt > 0) for gt in gts])
        return {official_term_name(name, len(levels)): value for name, value in terms.items()}
    return _official_terms_from_dict(variant, outputs, depth_gt_levels)


def official_term_name(name: str, num_levels: int) -> str:
    """``stage{s}_<term>`` (coarsest first) -> the official finest-first ``level{L-1-s}_<term>``."""
    if not name.startswith("stage"):
        return name
    stage, term = name[len("stage") :].split("_", 1)
    return f"level{num_levels - 1 - int(stage)}_{term}"


def _official_terms_from_dict(
    variant: str, outputs: Mapping[str, Any], depth_gt_levels: Sequence[Tensor]
) -> dict[str, Tensor]:
    """The same loss computed from the official output keys alone (no ``network_output``)."""
    estimates = outputs["depth_est_list"]
    terms: dict[str, Tensor] = {}
    total: Tensor | None = None
    for i, est in enumerate(estimates):
        gt = depth_gt_levels[i].float()
        if variant == "cvp_mvsnet":
            term = smooth_l1_masked(est, gt, gt > CVP_VALID_DEPTH)
            terms[f"level{i}_sl1"] = term
        else:
            if i >= len(MSCVP_LEVEL_WEIGHTS):
                raise ValueError(
                    f"the official MSCVP loss weights {len(MSCVP_LEVEL_WEIGHTS)} levels, got {len(estimates)}"
                )
            mask = gt > 0
            sl1 = smooth_l1_masked(est, gt, mask)
            terms[f"level{i}_sl1"] = sl1
            if i == 1:
                target = unimodal_target(
                    outputs["depth_index"], gt * mask, outputs["variances"][0].squeeze(1)
                )
                focal = stereo_focal_loss_released(
                    outputs["cost_volumn"][0], target, mask, gamma=MSCVP_FOCAL_GAMMA
                )
                conf = confidence_loss_released(outputs["confidences"][0])
                terms["level1_focal"] = focal
                terms["level1_confidence"] = conf
                term = (focal + sl1 + MSCVP_CONFIDENCE_WEIGHT * conf) * MSCVP_LEVEL_WEIGHTS[i]
            else:
                term = sl1 * MSCVP_LEVEL_WEIGHTS[i]
        total = term if total is None else total + term
    assert total is not None
    terms["total"] = total
    return terms


def official_loss(variant: str, outputs: Mapping[str, Any], depth_gt_levels: Sequence[Tensor]) -> Tensor:
    """The official training loss (scalar tensor) for ``OfficialModel`` outputs.

    CVP-MVSNet: sum over levels of smooth L1 on pixels with gt > 425. MSCVP-MVSNet: weights (2, 1, 0.5)
    finest first on gt > 0; level 1 adds the released stereo focal loss (gamma 50, on the probabilities:
    a double softmax) and 80 x the released confidence loss (a double sigmoid).
    """
    return official_loss_terms(variant, outputs, depth_gt_levels)["total"]
