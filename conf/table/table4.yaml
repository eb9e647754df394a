# @package _global_
# Table 4 (training and evaluation resolution on DTU): 2 trainings, then 8 evaluations that reuse
# their checkpoints (each training evaluated with 7, 6, 5 and 4 pyramid levels = the paper's 6/5/4/3).
# `python -m mscvp_lit -m table=table4 data.root=... data.dtu_gt_root=...`
# The trainings come first in the sweep and an evaluation reads
# <sweep dir>/<training experiment>_seed<seed>/checkpoints/last.ckpt, so every job needs the
# previous ones finished: max_batch_size 1 hands the launcher one job at a time (any launcher).
# To run the two trainings in parallel (hydra/launcher=slurm or local), use two sweeps into one dir:
#   python -m mscvp_lit -m table=table4_train hydra.sweep.dir=outputs/table4/run1 hydra/launcher=slurm
#   python -m mscvp_lit -m table=table4_eval  hydra.sweep.dir=outputs/table4/run1 hydra/launcher=slurm
# Only experiment and seed may be swept here (job dirs are named after them, not numbered).
# Collect: `python -m mscvp_lit.tables collect <sweep dir>`.
task_name: table4

hydra:
  sweep:
    # must match the evaluation rows' table4.train_dir
    subdir: ${experiment_name}_seed${seed}
  sweeper:
    max_batch_size: 1
    params:
      experiment: >-
        table4_train_40x32,table4_train_20x16,
        table4_eval_40x32_25x18,table4_eval_20x16_25x18,
        table4_eval_40x32_50x37,table4_eval_20x16_50x37,
        table4_eval_40x32_100x74,table4_eval_20x16_100x74,
        table4_eval_40x32_200x148,table4_eval_20x16_200x148
