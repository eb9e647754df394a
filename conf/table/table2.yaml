# @package _global_
# Table 2 (depth hypothesis strategies on DTU): its four rows, in the paper's order.
# `python -m mscvp_lit -m table=table2 data.root=... data.dtu_gt_root=...` (add seed=1,2,3 for repeats).
# Collect: `python -m mscvp_lit.tables collect <sweep dir>`.
task_name: table2

hydra:
  sweep:
    subdir: ${hydra.job.num}_${experiment_name}_seed${seed}
  sweeper:
    params:
      experiment: strategy_dhs1,strategy_dhs1_dhs2,strategy_dhs1_dhs3,strategy_dhs1_dhs2_dhs3
