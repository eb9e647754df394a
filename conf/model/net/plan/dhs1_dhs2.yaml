# DHS1 + DHS2 ablation (Table 2): DHS2(32) at every finer level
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
      _target_: mscvp_lit.models.components.hypotheses.VarianceBasedRange
      num_hypotheses: 32
      lam: 1.5
      keep_valid: true
  - _target_: mscvp_lit.models.plan.LevelPlan
    unet: refine
    strategy:
      _target_: mscvp_lit.models.components.hypotheses.VarianceBasedRange
      num_hypotheses: 32
      lam: 1.5
      keep_valid: true
