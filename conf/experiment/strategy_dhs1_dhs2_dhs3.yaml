# @package _global_
# Table 2 (strategies), row "DHS1+DHS2+DHS3": DHS1 (48) coarsest, DHS2 (32) at level L-2, DHS3 (8)
# at every finer level: the paper's multi-strategies.
# Published (DTU, mm): acc 0.389, comp 0.279, overall 0.334.
# Interpretation: U^2Net, no AUF (see strategy_dhs1.yaml) - the same network as ablation_ms_u2net.
defaults:
  - protocol/dtu
  - override /model/net/plan: dhs1_dhs2_dhs3
  - override /model/net/auf: none

task_name: strategy_dhs1_dhs2_dhs3
experiment_name: strategy_dhs1_dhs2_dhs3
tags: [table2, strategy_dhs1_dhs2_dhs3]
