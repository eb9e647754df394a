# @package _global_
# Table 3 (ablation study on DTU): its six rows, in the paper's order.
# `python -m mscvp_lit -m table=table3 data.root=... data.dtu_gt_root=...` (add seed=1,2,3 for repeats;
# `experiment=ablation_ms,ablation_ours` on the command line runs a subset).
# Collect: `python -m mscvp_lit.tables collect <sweep dir>`.
task_name: table3

hydra:
  sweep:
    subdir: ${hydra.job.num}_${experiment_name}_seed${seed}
  sweeper:
    params:
      experiment: ablation_cvp,ablation_ms,ablation_u2net,ablation_ms_auf,ablation_ms_u2net,ablation_ours
