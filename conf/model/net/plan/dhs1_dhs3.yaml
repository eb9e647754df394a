# Table 2 row "DHS1+DHS3": DHS3 from stage 2 on, D^2 = 32 at stage 2 (paper: the D of each stage is the
# same in every row) and D^3 = 8 at every finer stage; the same regularizer roles as the other rows (long range
# for stages 1-2, refine after).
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
      _target_: mscvp_lit.models.components.hypotheses.EpipolarHypotheses
      num_hypotheses: 32
      pixel_interval: 1.0
      train_interval: null
      test_interval: null
      solver: least_squares
  - _target_: mscvp_lit.models.plan.LevelPlan
    regularizer: refine
    auf: false
    strategy:
      _target_: mscvp_lit.models.components.hypotheses.EpipolarHypotheses
      num_hypotheses: 8
      pixel_interval: 1.0
      train_interval: null
      test_interval: null
      solver: least_squares
