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
# K of each pyramid level: scale (rows 0-1 / the size ratio, the released rule) | pixel_centres
# (c/2 - 0.25 per halving, exact for the warper's integer pixel centres; experiments/README.md)
level_intrinsics: scale
