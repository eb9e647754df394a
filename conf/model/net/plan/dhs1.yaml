# DHS1 ablation (Table 2): DHS1(48) coarsest, hand-set uniform ranges [40, 20, 10, 5] at finer levels
_target_: mscvp_lit.models.plan.HypothesisPlan
levels:
  - _target_: mscvp_lit.models.plan.LevelPlan
    unet: long_range
    strategy:
      _target_: mscvp_lit.models.components.hypotheses.UniformFullRange
      num_hypotheses: 48
  - _target_: mscvp_lit.models.plan.LevelPlan
    unet: long_range
    strategy:
      _target_: mscvp_lit.models.components.hypotheses.UniformAroundDepth
      num_hypotheses: 8
      # full range width per refinement stage (stage 2..5 of Table 2), last repeats
      ranges: [40.0, 20.0, 10.0, 5.0]
  - _target_: mscvp_lit.models.plan.LevelPlan
    unet: refine
    strategy:
      _target_: mscvp_lit.models.components.hypotheses.UniformAroundDepth
      num_hypotheses: 8
      # full range width per refinement stage (stage 2..5 of Table 2), last repeats
      ranges: [40.0, 20.0, 10.0, 5.0]
