# MSCVP 'Ours' (paper D^1 = 48, D^2 = 32, D^3 = 8): DHS1(48) at stage 1, DHS2(32) with AUF at stage 2
# (level L-2), DHS3(8) at every finer stage; long-range UNet for stages 1-2, refine UNet after.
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
      _target_: mscvp_lit.models.components.hypotheses.VarianceBasedRange
      num_hypotheses: 32
      lam: 1.5
      keep_valid: true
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
