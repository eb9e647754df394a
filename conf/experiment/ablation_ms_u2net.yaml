# @package _global_
# Table 3 (ablation), row "CVP-MS-U^2Net": multi-strategies and U^2Net, no AUF.
# Published (DTU, mm): acc 0.389, comp 0.279, overall 0.334 (the same numbers as Table 2's
# "DHS1+DHS2+DHS3", which is this configuration: strategy_dhs1_dhs2_dhs3.yaml).
defaults:
  - protocol/dtu
  - override /model/net/auf: none

task_name: ablation_ms_u2net
experiment_name: ablation_ms_u2net
tags: [table3, ablation_ms_u2net]
