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
# BatchNorm with running statistics ("batch": each level's own statistics, as the released eval.py)
eval_num_levels: null
eval_batchnorm: running
