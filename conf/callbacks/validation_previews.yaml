# depth | error | confidence previews and the depth-range figure of the first num_views validation views,
# logged to wandb (val/previews, val/depth_range) and TensorBoard after every every_n_passes-th validation
validation_previews:
  _target_: mscvp_lit.callbacks.validation_previews.ValidationPreviews
  num_views: 4
  every_n_passes: 1
  # colour-scale maximum of the error preview (depth units, mm on DTU); null: the 95th percentile of
  # each view's errors
  error_vmax: null
