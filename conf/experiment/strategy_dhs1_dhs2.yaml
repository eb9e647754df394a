# @package _global_
# Table 2 (strategies), row "DHS1+DHS2": DHS1 (48) at the coarsest level, variance-based DHS2 (32)
# at every finer level.
# Published (DTU, mm): acc 0.338, comp 0.349, overall 0.344.
# Interpretation: U^2Net, no AUF (see strategy_dhs1.yaml).
defaults:
  - protocol/dtu
  - override /model/net/plan: dhs1_dhs2
  - override /model/net/auf: none

task_name: strategy_dhs1_dhs2
experiment_name: strategy_dhs1_dhs2
tags: [table2, strategy_dhs1_dhs2]
