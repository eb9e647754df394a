_target_: lightning.pytorch.Trainer
accelerator: auto
devices: 1
num_nodes: 1
strategy: auto
precision: 32-true
max_epochs: 40
min_epochs: 1
check_val_every_n_epoch: 1
log_every_n_steps: 10
num_sanity_val_steps: 0
gradient_clip_val: null
# grid_sample's CUDA backward has no deterministic kernel: warn instead of failing
deterministic: warn
benchmark: false
enable_model_summary: false
# checkpoints are written to a temporary file and renamed: a failed save leaves no truncated file
plugins:
  - _target_: mscvp_lit.checkpoints.AtomicCheckpointIO
