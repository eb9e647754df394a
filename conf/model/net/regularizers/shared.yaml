# one 3D UNet for every pyramid level (CVP-MVSNet); in_channels comes from the cost volume
_target_: mscvp_lit.models.components.unet.SharedRegularizers
_partial_: true
