# How the network runs, apart from what it computes (mscvp_lit.models.execution.ExecutionSettings); the
# results do not change beyond float rounding. "Inference" = no gradient needed.
_target_: mscvp_lit.models.execution.ExecutionSettings
# in inference, run the feature extractor on at most this many pixels per call (null: no tiling)
max_feature_pixels: 262144
# in inference, warp in row chunks of at most this many elements (null: never chunk)
max_warp_elements: 4194304
# in inference, regularise in bands of rows so that the widest UNet activation holds at most this many
# elements (never with batch-statistics BatchNorm, whose statistics need the whole volume)
max_unet_elements: 33554432
# activation layout of the convolutions: auto (channels-last on the CPU), channels_last or contiguous
memory_format: auto
# bfloat16 / float16: the learned layers run under autocast in inference (geometry and softmax stay float32)
inference_dtype: null
# in inference, reuse the pyramid features of images seen in recent samples (a scan's test loop shows each
# image about five times), up to this many bytes; null: compute them for every sample
feature_cache_bytes: 536870912
