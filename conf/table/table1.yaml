# @package _global_
# Table 1 (quantitative results on DTU), the row this project reproduces: "Ours".
# `python -m mscvp_lit -m table=table1 data.root=... data.dtu_gt_root=...`; the other rows of the
# table are published results of other methods (src/mscvp_lit/tables/paper_tables/table1.csv).
# Collect: `python -m mscvp_lit.tables collect <sweep dir>`.
task_name: table1

hydra:
  sweep:
    # job number first: extra swept keys (e.g. seed=1,2,3) never share a directory
    subdir: ${hydra.job.num}_${experiment_name}_seed${seed}
  sweeper:
    params:
      experiment: main_dtu
