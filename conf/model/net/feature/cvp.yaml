# CVP-MVSNet's feature extractor (the paper's weights-shared feature extraction module): nine 3x3 convs +
# LeakyReLU(0.1), shared across views and pyramid levels
_target_: mscvp_lit.models.components.features.FeatureExtractor
channels: [3, 64, 64, 64, 32, 32, 32, 16, 16, 16]
negative_slope: 0.1
