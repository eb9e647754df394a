# CVP-MVSNet exactly as the released code computes it (for converted official checkpoints):
# in-place variance quirk, official grid normalisation, fixed 6.8085 mm DHS3 interval while training.
defaults:
  - feature: cvp
  - cost_volume: variance_official
  - unet: shared
  - plan: cvp_official
  - auf: none
  - warping: official
  - _self_

_target_: mscvp_lit.models.network.PyramidMVSNet
num_levels: 3
max_warp_elements: 4194304
# without gradients, run the feature extractor on at most this many pixels per call (null: no tiling)
max_feature_pixels: 262144
# in inference, regularise in bands of rows so that the widest UNet activation holds at most this many elements
max_unet_elements: 33554432
# the official NCHW / NCDHW layouts, so that training from converted checkpoints rounds as the official
# code does; for evaluation, model.net.memory_format=auto is about 1.6x faster on the CPU (same results
# within the test-mode fixtures' 2.5e-3 mm)
memory_format: contiguous
# bfloat16 / float16: the learned layers run under autocast in inference (geometry and softmax stay float32)
inference_dtype: null
# evaluated as the released eval.sh / eval.py do unless model.test_num_levels / model.test_batchnorm say
# otherwise: 5 pyramid levels (nscale 5) and batch-statistics BatchNorm (eval.py never calls model.eval())
eval_num_levels: 5
eval_batchnorm: batch
