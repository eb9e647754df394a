# @package _global_
# Table 2 (strategies), row "DHS1": uniform sampling at every level; after the coarsest level (48
# planes over the whole range) each level samples a hand-set range [40, 20, 10, 5] (stages 2-5; finer
# levels repeat the last) around the upsampled depth.
# Published (DTU, mm): acc 0.444, comp 0.361, overall 0.402.
# Interpretation: Table 2's rows use U^2Net and no AUF - its "DHS1+DHS2+DHS3" row has exactly the
# numbers of Table 3's "CVP-MS-U^2Net" - so every strategy row is that network with another plan.
defaults:
  - protocol/dtu
  - override /model/net/plan: dhs1
  - override /model/net/auf: none

task_name: strategy_dhs1
experiment_name: strategy_dhs1
tags: [table2, strategy_dhs1]
