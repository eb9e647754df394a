# The paper's final model, MSCVP-MVSNet ("Ours"): GWC cost volume, U^2Net (long_range + refine UNets),
# DHS1(48) -> DHS2(32) at level L-2 -> DHS3(8), AUF head at level L-2. Consistent conventions.
defaults:
  - feature: cvp
  - cost_volume: gwc
  - regularizers: u2net
  - plan: mscvp
  - auf: paper
  - warping: consistent
  - execution: default
  - _self_

_target_: mscvp_lit.models.network.PyramidMVSNet
# pyramid levels including the input, during training (test: model.test_num_levels, 3..7)
num_levels: 3
# a pixel no source view sees at any hypothesis: the coarser level's depth (range middle at the coarsest
# level) with confidence 0 ("official": the network's soft-argmax over its zero cost, as released)
unseen_pixels: coarser
# K of each pyramid level: scale (rows 0-1 / the size ratio, the released rule) | pixel_centres
# (c/2 - 0.25 per halving, exact for the warper's integer pixel centres; experiments/README.md)
level_intrinsics: scale
