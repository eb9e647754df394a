# @package _global_
# Makes any run tiny: a few steps at 160x128, on the CPU, CSV logging only. It runs on the data named on
# the command line (`data=blendedmvs data.root=... debug=smoke`), else on the built-in synthetic scenes
# (in the layout of the experiment's data, `synthetic_layout`), so that
# `python -m mscvp_lit experiment=ablation_ms_u2net debug=smoke` and `-m table=table3 debug=smoke` need
# no download. Only keys every DataModule accepts are set here.
defaults:
  - override /data: synthetic
  - override /logger: csv

trainer:
  accelerator: cpu
  devices: 1
  strategy: auto
  num_nodes: 1
  precision: 32-true
  max_epochs: 1
  limit_train_batches: 4
  limit_val_batches: 1
  # 4 test views (test_batch_size 1): a reference and 3 other tested views, the most any fusion preset
  # asks to agree (min_views), so the smoke run can fuse a cloud; with 2 every cloud stayed empty
  limit_test_batches: 4
  log_every_n_steps: 1
callbacks:
  test_export:
    # after 4 steps no pixel is confident, and under fusibile's 0.13-pixel disparity check no 3 views
    # agree (0 points in a table row's smoke run): the smoke run fuses every pixel that one other view
    # confirms, so that fusion and the point-cloud metrics run end to end (a check of the pipeline, not
    # of the cloud's quality)
    fusion_overrides: {conf_threshold: 0.0, min_views: 1}
data:
  num_workers: 0
  pin_memory: false
  persistent_workers: false
  batch_size: 1
  val_batch_size: null
  test_batch_size: 1
  # every split resized to 160x128 (K follows); 128 rows keep 7-level evaluations (Table 4) possible
  train_resize: [128, 160]
  train_crop: null
  val_resize: [128, 160]
  val_crop: null
  test_resize: [128, 160]
  test_crop: null
