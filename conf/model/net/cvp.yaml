# CVP-MVSNet: variance cost volume, one shared UNet, DHS1(48) then DHS3(8) at every finer level, no AUF.
defaults:
  - feature: cvp
  - cost_volume: variance
  - unet: shared
  - plan: cvp
  - auf: none
  - warping: consistent
  - _self_

_target_: mscvp_lit.models.network.PyramidMVSNet
num_levels: 3
auf_stage: 1
max_warp_elements: 67108864
# without gradients, run the feature extractor on at most this many pixels per call (null: no tiling)
max_feature_pixels: 524288
# in inference, regularise in bands of rows so that the widest UNet activation holds at most this many elements
max_unet_elements: 67108864
