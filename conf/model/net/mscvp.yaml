# The paper's final model, MSCVP-MVSNet ("Ours"): GWC cost volume, U^2Net (long_range + refine UNets),
# DHS1(48) -> DHS2(32) at level L-2 -> DHS3(8), AUF head at level L-2. Consistent conventions.
defaults:
  - feature: cvp
  - cost_volume: gwc
  - unet: u2net
  - plan: mscvp
  - auf: paper
  - warping: consistent
  - _self_

_target_: mscvp_lit.models.network.PyramidMVSNet
# pyramid levels including the input, during training (test: model.test_num_levels, 3..7)
num_levels: 3
# without gradients, warp in row chunks of at most this many elements (null: never chunk)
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
