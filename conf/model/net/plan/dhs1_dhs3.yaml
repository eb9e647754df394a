# DHS1 + DHS3 ablation (Table 2): same levels as cvp
_target_: mscvp_lit.models.plan.HypothesisPlan
levels:
  - _target_: mscvp_lit.models.plan.LevelPlan
    unet: long_range
    strategy:
      _target_: mscvp_lit.models.components.hypotheses.UniformFullRange
      num_hypotheses: 48
  - _target_: mscvp_lit.models.plan.LevelPlan
    unet: refine
    strategy:
      _target_: mscvp_lit.models.components.hypotheses.EpipolarHypotheses
      num_hypotheses: 8
      pixel_interval: 1.0
      # null: geometric interval also while training (the released code: 6.8085 mm on DTU)
      train_interval: null
      test_interval: null
      solver: least_squares
