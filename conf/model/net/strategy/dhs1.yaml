# DHS1, uniform: num_hypotheses planes over the sample's whole depth range (the coarsest stage; D^1 = 48)
_target_: mscvp_lit.models.components.hypotheses.UniformFullRange
num_hypotheses: 48
