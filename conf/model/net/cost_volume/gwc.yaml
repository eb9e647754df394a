# group-wise correlation (GwcNet), G groups over the feature channels (MSCVP-MVSNet)
_target_: mscvp_lit.models.components.cost_volume.GroupCorrelationCost
groups: 4
