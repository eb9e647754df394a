# MSCVP-MVSNet exactly as the released code computes it (for converted official checkpoints):
# official grid normalisation, unclamped DHS2 band, fixed 6.8085 mm DHS3 interval while training.
defaults:
  - feature: cvp
  - cost_volume: gwc
  - regularizers: u2net
  - plan: mscvp_official
  - auf: released
  - warping: official
  - execution: official
  # the module's test-time settings as the released eval.py (model.test_num_levels: 5, batch BatchNorm)
  - /model/evaluation: released
  - _self_

_target_: mscvp_lit.models.network.PyramidMVSNet
num_levels: 3
# a pixel no source view sees keeps the network's soft-argmax over its zero cost, as released (such pixels
# occur at the borders of ordinary inputs); the default network gives it the coarser depth, confidence 0
unseen_pixels: official
# K of each pyramid level: rows 0-1 / the size ratio, as the released code (no half-pixel shift)
level_intrinsics: scale
