# MSCVP as released: unclamped DHS2 band, fixed 6.8085 mm DHS3 interval while training, official solve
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
      keep_valid: false
  - _target_: mscvp_lit.models.plan.LevelPlan
    regularizer: refine
    auf: false
    strategy:
      _target_: mscvp_lit.models.components.hypotheses.EpipolarHypotheses
      num_hypotheses: 8
      pixel_interval: 1.0
      train_interval: 6.8085
      test_interval: null
      solver: official
