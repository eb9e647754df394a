# CVP-MVSNet as released: two plan entries (DHS1(48), then DHS3(8) repeated), the AUF flag on stage 2 and
# the refine role from stage 2 on; fixed 6.8085 mm DHS3 interval while training, official epipolar solve
defaults:
  - /model/net/strategy@levels.stage1.strategy: dhs1
  - /model/net/strategy@levels.stage2.strategy: dhs3_official
  - _self_

_target_: mscvp_lit.models.plan.HypothesisPlan
levels:
  stage1: {regularizer: long_range}
  stage2: {regularizer: refine, auf: true}
