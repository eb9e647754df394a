# CVP-MVSNet: DHS1(48) at the coarsest level, DHS3(8) at every finer level (coarsest first; the last entry
# repeats). The AUF head, where a network has one (Table 3 "CVP-MS-Auf" style rows), filters stage 2.
# train_interval null: the geometric 1-pixel interval also while training (the released code: 6.8085 mm on DTU)
_target_: mscvp_lit.models.plan.HypothesisPlan
levels:
  - _target_: mscvp_lit.models.plan.LevelPlan
    unet: long_range
    strategy:
      _target_: mscvp_lit.models.components.hypotheses.UniformFullRange
      num_hypotheses: 48
  - _target_: mscvp_lit.models.plan.LevelPlan
    unet: refine
    auf: true
    strategy:
      _target_: mscvp_lit.models.components.hypotheses.EpipolarHypotheses
      num_hypotheses: 8
      pixel_interval: 1.0
      train_interval: null
      test_interval: null
      solver: least_squares
