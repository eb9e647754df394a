# Table 2 row "DHS1+DHS2": DHS2 from stage 2 on, D^2 = 32 at stage 2 and D^3 = 8 at every finer stage.
_target_: mscvp_lit.models.plan.HypothesisPlan
levels:
  - _target_: mscvp_lit.models.plan.LevelPlan
    regularizer: long_range
    strategy:
      _target_: mscvp_lit.models.components.hypotheses.UniformFullRange
      num_hypotheses: 48
  - _target_: mscvp_lit.models.plan.LevelPlan
    regularizer: long_range
    auf: true
    strategy:
      _target_: mscvp_lit.models.components.hypotheses.VarianceBasedRange
      num_hypotheses: 32
      lam: 1.5
      keep_valid: true
  - _target_: mscvp_lit.models.plan.LevelPlan
    regularizer: refine
    auf: false
    strategy:
      _target_: mscvp_lit.models.components.hypotheses.VarianceBasedRange
      num_hypotheses: 8
      lam: 1.5
      keep_valid: true
