# @package _global_
# Table 2 (strategies), row "DHS1+DHS3": DHS1 (48) at the coarsest level, epipolar DHS3 at every finer
# level (CVP-MVSNet's strategies) with the paper's D^2 = 32 at stage 2 and 8 after (Table 3's CVP rows
# keep CVP-MVSNet's 8 at stage 2: experiments/README.md, "Interpretations", item 3).
# Published (DTU, mm): acc 0.404, comp 0.321, overall 0.362.
# Interpretation: U^2Net, no AUF (see strategy_dhs1.yaml).
defaults:
  - protocol/dtu
  - override /model/net/plan: dhs1_dhs3
  - override /model/net/auf: none

task_name: strategy_dhs1_dhs3
experiment_name: strategy_dhs1_dhs3
tags: [table2, strategy_dhs1_dhs3]
