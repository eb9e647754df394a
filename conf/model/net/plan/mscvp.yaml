# MSCVP 'Ours' (paper D^1 = 48, D^2 = 32, D^3 = 8): DHS1(48) at stage 1, DHS2(32) with AUF at stage 2
# (level L-2), DHS3(8) at every finer stage. DHS3's train_interval null: the geometric 1-pixel interval also
# while training (the released code: 6.8085 mm on DTU, plan mscvp_official)
defaults:
  - /model/net/strategy@levels.stage1.strategy: dhs1
  - /model/net/strategy@levels.stage2.strategy: dhs2
  - /model/net/strategy@levels.stage3.strategy: dhs3
  - _self_

_target_: mscvp_lit.models.plan.HypothesisPlan
# coarsest first; the last stage repeats at finer levels. Regularizer roles as in every row (long range for
# stages 1-2, refine after: they matter with U^2Net); the AUF head, where a network has one, filters stage 2.
levels:
  stage1: {regularizer: long_range}
  stage2: {regularizer: long_range, auf: true}
  stage3: {regularizer: refine}
