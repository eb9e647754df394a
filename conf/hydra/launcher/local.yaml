# Several sweep jobs at once on one machine (joblib, separate processes):
# `python -m mscvp_lit -m table=table3 hydra/launcher=local hydra.launcher.n_jobs=3`.
# Each job must use a single device (trainer.devices=1, the default): Lightning's DDP launcher re-runs
# the command line, which inside a multirun would relaunch the whole sweep. Jobs on one GPU share its
# memory; CUDA_VISIBLE_DEVICES applies to all of them. Table 4 needs its training jobs to finish before
# its evaluation jobs start: run table4_train and then table4_eval (see experiments/README.md).
defaults:
  - joblib

# concurrently running jobs (-1: one per CPU core)
n_jobs: 2
prefer: processes
verbose: 0
