# CVP-MVSNet's strategies: DHS1(48) at the coarsest stage, DHS3(8) at every finer stage (coarsest first; the
# last entry repeats). regularizer roles as in every row (long range for stages 1-2, refine after), which only
# matter with U^2Net (Table 3 "CVP-U^2Net"); an AUF head, where a network has one, filters stage 2.
# train_interval null: the geometric 1-pixel interval also while training (the released code: 6.8085 mm on DTU)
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
      num_hypotheses: 8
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
