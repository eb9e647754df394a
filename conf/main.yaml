# The mscvp_lit app: `python -m mscvp_lit [overrides]`.
# Default: the paper's final model (MSCVP-MVSNet, "Ours") trained and tested on built-in synthetic scenes.
defaults:
  - _self_
  - paths: default
  - data: synthetic
  - model: mscvp
  - trainer: synthetic
  - logger: wandb
  - callbacks: synthetic
  - hydra: default
  - optional experiment: null
  - optional table: null
  - optional debug: null

task_name: mscvp
train: true
test: true
# resume (train: true) or evaluate (train: false) from this Lightning checkpoint
ckpt_path: null
seed: 42
# stop on a non-finite loss (false: skip that batch with a warning)
stop_on_nonfinite_loss: true
