# MSCVP as released: unclamped DHS2 band, fixed 6.8085 mm DHS3 interval while training, official solve
defaults:
  - /model/net/strategy@levels.stage1.strategy: dhs1
  - /model/net/strategy@levels.stage2.strategy: dhs2
  - /model/net/strategy@levels.stage3.strategy: dhs3_official
  - _self_

_target_: mscvp_lit.models.plan.HypothesisPlan
# coarsest first; the last stage repeats at finer levels. Regularizer roles as in every row (long range for
# stages 1-2, refine after: they matter with U^2Net); the AUF head, where a network has one, filters stage 2.
levels:
  stage1: {regularizer: long_range}
  stage2: {regularizer: long_range, auf: true, strategy: {keep_valid: false}}
  stage3: {regularizer: refine}
