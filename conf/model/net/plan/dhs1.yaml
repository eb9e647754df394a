# Table 2 row "DHS1": uniform sampling at every stage. Stage 1: 48 planes over the whole range; stage 2:
# D^2 = 32 samples over a hand-set range of 40 around the upsampled depth; stages 3-5: D^3 = 8 samples over
# 20, 10, 5 (paper: "[40, 20, 10, 5] from 2nd to 5th stage"; finer stages repeat 5). regularizer roles as every row.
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
      _target_: mscvp_lit.models.components.hypotheses.UniformAroundDepth
      num_hypotheses: 32
      # full range width per stage, indexed by stage: stage 2 (the entry after the coarsest) 40, stage 3 20, ...
      ranges: [40.0, 20.0, 10.0, 5.0]
  - _target_: mscvp_lit.models.plan.LevelPlan
    regularizer: refine
    auf: false
    strategy:
      _target_: mscvp_lit.models.components.hypotheses.UniformAroundDepth
      num_hypotheses: 8
      # full range width per stage, indexed by stage: stage 2 (the entry after the coarsest) 40, stage 3 20, ...
      ranges: [40.0, 20.0, 10.0, 5.0]
