"""Faithful PyramidMVSNet instances that compute exactly what the official networks compute."""

from __future__ import annotations

import functools

from mscvp_lit.compat.keys import check_variant
from mscvp_lit.models.components.auf import AUFHead
from mscvp_lit.models.components.cost_volume import GroupCorrelationCost, VarianceCost
from mscvp_lit.models.components.features import FeatureExtractor
from mscvp_lit.models.components.hypotheses import EpipolarHypotheses, UniformFullRange, VarianceBasedRange
from mscvp_lit.models.components.unet import LongRangeRefineRegularizers, SharedRegularizer
from mscvp_lit.models.components.warping import HomographyWarper
from mscvp_lit.models.execution import ExecutionSettings
from mscvp_lit.models.network import PyramidMVSNet
from mscvp_lit.models.plan import HypothesisPlan, LevelPlan

# the released code's hard-coded DHS3 training interval on DTU (mm): half the coarse plane spacing
OFFICIAL_TRAIN_INTERVAL = 6.8085
# Memory format per official mode. Training replays keep the official NCHW / NCDHW layouts: the same
# convolution kernels round the same way, which the train-mode fixtures (batch-statistics BatchNorm on
# tiny volumes, a discrete confidence) need. Inference uses the fast default ("auto": channels-last on
# the CPU); the test-mode fixtures hold with it. The inference chunk limits keep their defaults too.
OFFICIAL_MEMORY_FORMAT = {"train": "contiguous", "test": "auto"}


def faithful_network(variant: str, num_levels: int, mode: str) -> PyramidMVSNet:
    """PyramidMVSNet with the official settings of ``variant``.

    ``mode`` is the official ``args.mode``: "train" uses the fixed DHS3 interval (6.8085 mm) whatever
    the BatchNorm mode; "test" computes the geometric interval (1 pixel in the first source view).
    """
    check_variant(variant)
    if mode not in ("train", "test"):
        raise ValueError(f"official mode must be 'train' or 'test', got {mode!r}")
    fixed = OFFICIAL_TRAIN_INTERVAL if mode == "train" else None
    refine = LevelPlan(
        EpipolarHypotheses(
            8, pixel_interval=1.0, train_interval=fixed, test_interval=fixed, solver="official"
        ),
        unet="refine",
    )
    coarse = LevelPlan(UniformFullRange(48), unet="long_range")
    if variant == "cvp_mvsnet":
        return PyramidMVSNet(
            feature=FeatureExtractor(),
            cost_volume=VarianceCost(ref_squared=True),
            unet=SharedRegularizer,
            plan=HypothesisPlan([coarse, refine][:num_levels]),
            auf=None,
            warping=HomographyWarper(align_corners=False, float64_projection=False),
            num_levels=num_levels,
            execution=ExecutionSettings(memory_format=OFFICIAL_MEMORY_FORMAT[mode]),
        )
    band = LevelPlan(VarianceBasedRange(32, lam=1.5, keep_valid=False), unet="long_range", auf=True)
    return PyramidMVSNet(
        feature=FeatureExtractor(),
        cost_volume=GroupCorrelationCost(groups=4),
        unet=LongRangeRefineRegularizers,
        plan=HypothesisPlan([coarse, band, refine][:num_levels]),
        auf=functools.partial(AUFHead, scale=5.0),
        warping=HomographyWarper(align_corners=False, float64_projection=False),
        num_levels=num_levels,
        execution=ExecutionSettings(memory_format=OFFICIAL_MEMORY_FORMAT[mode]),
    )
