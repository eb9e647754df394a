# CVP-MVSNet variance cost (true variance over reference + sources), 16 channels
_target_: mscvp_lit.models.components.cost_volume.VarianceCost
ref_squared: false
