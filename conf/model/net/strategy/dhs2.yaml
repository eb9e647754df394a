# DHS2, variance based: a band of lam standard deviations of the coarser level's distribution, with a
# learned scale (D^2 = 32); keep_valid floors the band so that it never collapses (false: as released)
_target_: mscvp_lit.models.components.hypotheses.VarianceBasedRange
num_hypotheses: 32
lam: 1.5
keep_valid: true
