# Table 2 row "DHS1+DHS2": DHS2 from stage 2 on, D^2 = 32 at stage 2 and D^3 = 8 at every finer stage.
defaults:
  - /model/net/strategy@levels.stage1.strategy: dhs1
  - /model/net/strategy@levels.stage2.strategy: dhs2
  - /model/net/strategy@levels.stage3.strategy: dhs2
  - _self_

_target_: mscvp_lit.models.plan.HypothesisPlan
# coarsest first; the last stage repeats at finer levels. Regularizer roles as in every row (long range for
# stages 1-2, refine after: they matter with U^2Net); the AUF head, where a network has one, filters stage 2.
levels:
  stage1: {regularizer: long_range}
  stage2: {regularizer: long_range, auf: true}
  stage3: {regularizer: refine, strategy: {num_hypotheses: 8}}
