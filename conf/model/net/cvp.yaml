# CVP-MVSNet: variance cost volume, one shared UNet, DHS1(48) then DHS3(8) at every finer level, no AUF.
defaults:
  - feature: cvp
  - cost_volume: variance
  - regularizers: shared
  - plan: cvp
  - auf: none
  - warping: consistent
  - execution: default
  - _self_

_target_: mscvp_lit.models.network.PyramidMVSNet
num_levels: 3
# evaluation defaults (model.test_num_levels / model.test_batchnorm override them): null = num_levels;
# BatchNorm with each sample's own statistics at validation and test, as in training at batch size 1
# and as the released eval.py normalises ("running": running statistics; experiments/README.md,
# "Evaluation BatchNorm", has the measurements behind this default)
eval_num_levels: null
eval_batchnorm: batch
# K of each pyramid level: scale (rows 0-1 / the size ratio, the released rule) | pixel_centres
# (c/2 - 0.25 per halving, exact for the warper's integer pixel centres; experiments/README.md)
level_intrinsics: scale
