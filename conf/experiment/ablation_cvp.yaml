# @package _global_
# Table 3 (ablation), row "CVP (baseline)": epipolar DHS3 only (no DHS2), one shared 3D UNet, no AUF.
# Published (DTU, mm): acc 0.313, comp 0.394, overall 0.354.
# Interpretation: the baseline is the final model with those three components swapped back, so it
# keeps the GWC cost volume (see ablation_ours.yaml); CVP-MVSNet proper is conf/model/net/cvp.yaml.
defaults:
  - protocol/dtu
  - override /model/net/plan: cvp
  - override /model/net/regularizers: shared
  - override /model/net/auf: none

task_name: ablation_cvp
experiment_name: ablation_cvp
tags: [table3, ablation_cvp]
