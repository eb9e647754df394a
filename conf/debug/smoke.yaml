# @package _global_
# Makes any run tiny: a few steps on small built-in synthetic scenes, on the CPU, CSV logging only.
# e.g. `python -m mscvp_lit experiment=ablation_ms_u2net debug=smoke`, `python -m mscvp_lit -m table=table3 debug=smoke`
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
  limit_test_batches: 2
  log_every_n_steps: 1
data:
  num_workers: 0
  batch_size: 1
  # 128 rows keep 7-level evaluations (Table 4) possible
  image_size: [128, 160]
