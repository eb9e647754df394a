# @package _global_
# Table 3 (ablation), row "CVP-U^2Net": CVP's strategies (DHS1 coarsest, DHS3 every finer level) with
# the two-UNet regulariser (long-range UNet for the coarse levels, refine UNet for the finer ones), no AUF.
# Published (DTU, mm): acc 0.330, comp 0.379, overall 0.355.
# Interpretation: the plan's regularizer roles decide which levels use the long-range UNet (conf/model/net/plan/cvp.yaml).
defaults:
  - protocol/dtu
  - override /model/net/plan: cvp
  - override /model/net/auf: none

task_name: ablation_u2net
experiment_name: ablation_u2net
tags: [table3, ablation_u2net]
