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
max_warp_elements: 4194304
# without gradients, run the feature extractor on at most this many pixels per call (null: no tiling)
max_feature_pixels: 262144
# in inference, regularise in bands of rows so that the widest UNet activation holds at most this many elements
max_unet_elements: 33554432
# activation layout of the convolutions: auto (channels-last on the CPU), channels_last or contiguous
memory_format: auto
# bfloat16 / float16: the learned layers run under autocast in inference (geometry and softmax stay float32)
inference_dtype: null
# evaluation defaults (model.test_num_levels / model.test_batchnorm override them): null = num_levels;
# BatchNorm with running statistics ("batch": each level's own statistics, as the released eval.py)
eval_num_levels: null
eval_batchnorm: running
