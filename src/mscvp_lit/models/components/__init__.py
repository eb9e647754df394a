"""Network components, each an ``nn.Module`` chosen by Hydra ``_target_``."""

from mscvp_lit.models.components.auf import AUFHead
from mscvp_lit.models.components.confidence import photometric_confidence
from mscvp_lit.models.components.cost_volume import GroupCorrelationCost, VarianceCost
from mscvp_lit.models.components.features import FeatureExtractor, image_pyramid
from mscvp_lit.models.components.hypotheses import (
    EpipolarHypotheses,
    HypothesisStrategy,
    LevelContext,
    UniformAroundDepth,
    UniformFullRange,
    VarianceBasedRange,
)
from mscvp_lit.models.components.unet import (
    CostRegularizationUNet,
    LongRangeRefineRegularizers,
    SharedRegularizers,
)
from mscvp_lit.models.components.warping import HomographyWarper

__all__ = [
    "AUFHead",
    "CostRegularizationUNet",
    "EpipolarHypotheses",
    "FeatureExtractor",
    "GroupCorrelationCost",
    "HomographyWarper",
    "HypothesisStrategy",
    "LevelContext",
    "LongRangeRefineRegularizers",
    "SharedRegularizers",
    "UniformAroundDepth",
    "UniformFullRange",
    "VarianceBasedRange",
    "VarianceCost",
    "image_pyramid",
    "photometric_confidence",
]
