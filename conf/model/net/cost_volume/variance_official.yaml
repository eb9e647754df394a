# the released code's variance: the reference enters both sums as r^2 (in-place pow_ quirk)
_target_: mscvp_lit.models.components.cost_volume.VarianceCost
ref_squared: true
