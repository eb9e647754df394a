# Table 2 row "DHS1": uniform sampling at every stage. Stage 1: 48 planes over the whole range; stage 2:
# D^2 = 32 samples over a hand-set range of 40 around the upsampled depth; stages 3-5: D^3 = 8 samples over
# 20, 10, 5 (paper: "[40, 20, 10, 5] from 2nd to 5th stage"; finer stages repeat 5)
defaults:
  - /model/net/strategy@levels.stage1.strategy: dhs1
  - /model/net/strategy@levels.stage2.strategy: dhs1_around_depth
  - /model/net/strategy@levels.stage3.strategy: dhs1_around_depth
  - _self_

_target_: mscvp_lit.models.plan.HypothesisPlan
# coarsest first; the last stage repeats at finer levels. Regularizer roles as in every row (long range for
# stages 1-2, refine after: they matter with U^2Net); the AUF head, where a network has one, filters stage 2.
levels:
  stage1: {regularizer: long_range}
  stage2: {regularizer: long_range, auf: true}
  stage3: {regularizer: refine, strategy: {num_hypotheses: 8}}
