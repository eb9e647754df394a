# The mscvp_lit app: `python -m mscvp_lit [overrides]` (`--help` lists the groups and flags).
# Default: the paper's final model (MSCVP-MVSNet, "Ours") trained and tested on built-in synthetic scenes.
# The top-level keys are typed (mscvp_lit/config/schema.py), and experiment/table/debug must name an existing
# file: a typo stops the run before it starts.
defaults:
  - app_schema
  - _self_
  - paths: default
  - data: synthetic
  - model: mscvp
  # the data's default loss (conf/model/loss/default_<data>.yaml: the paper's on DTU and the built-in
  # scenes, scale_free on blendedmvs and mvsnet_folder); model/loss=... picks any other
  - model/loss: default_${data}
  - trainer: default
  - logger: wandb
  - callbacks: default
  # what the chosen data changes in trainer/callbacks (conf/schedule/<data>.yaml, where it has one: the
  # built-in scenes and DTU; the others run those groups as they are), before any experiment
  - optional schedule@_global_: ${data}
  - hydra: default
  # the paper's level reading (protocol/levels=released | resolution_labels): none by default; the DTU and
  # BlendedMVS experiments select released, and protocol/levels=... on the command line picks another
  - protocol/levels: null
  - experiment: null
  - table: null
  - debug: null

task_name: mscvp
# the run's name in metrics.json, the loggers and the tables (experiments name their row)
experiment_name: ${task_name}
tags: []
train: true
test: true
# resume (train: true) or evaluate (train: false) from this Lightning checkpoint
ckpt_path: null
# start from these weights (a converted official checkpoint or any Lightning checkpoint of this
# network) without its optimiser state or epoch: fine-tuning; init_strict=false tolerates missing keys
init_from: null
init_strict: true
seed: 42
# stop on a non-finite loss (false: skip that batch with a warning)
stop_on_nonfinite_loss: true
# a run dir that already holds results (metrics.json, checkpoints/, points/, depth/) is refused unless
# overwrite=true; resuming a training into its own dir (ckpt_path=<dir>/checkpoints/...) is not one
overwrite: false
sweep:
  # -m ... hydra.sweep.dir=<an earlier sweep> sweep.skip_done=true: run only its failed and missing rows
  skip_done: false
# layout of the built-in scenes (dtu | blendedmvs) when they stand in for an experiment's data
# (debug=smoke): BlendedMVS experiments set blendedmvs, so that its loader runs
synthetic_layout: dtu
# DHS3's hypothesis spacing in source-view pixels (conf/model/net/strategy/dhs3.yaml): 1, as CVP-MVSNet and
# the paper, on DTU and the built-in scenes; data=blendedmvs and data=mvsnet_folder set 0.5 in their
# schedule (conf/schedule/<data>.yaml says why). The *_official networks keep 1 whatever the data
epipolar_pixel_interval: 1.0
