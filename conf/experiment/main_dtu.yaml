# @package _global_
# Table 1 (DTU benchmark), row "Ours": the final model trained on DTU and evaluated on the 22 DTU
# evaluation scans (depth maps -> fused point clouds -> DTU accuracy / completeness).
# Published (DTU, mm): acc 0.379, comp 0.278, overall 0.328.
# The same run as Table 3 "Ours" (ablation_ours) and Table 4 "40x32 / 50x37 / 5".
defaults:
  - protocol/dtu

task_name: main_dtu
experiment_name: main_dtu
tags: [table1, main_dtu]
