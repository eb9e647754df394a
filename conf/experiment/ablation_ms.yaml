# @package _global_
# Table 3 (ablation), row "CVP-MS": multi-strategies (DHS1 coarsest, DHS2 at level L-2, DHS3 finer)
# with one shared 3D UNet and no AUF.
# Published (DTU, mm): acc 0.343, comp 0.439, overall 0.391.
defaults:
  - protocol/dtu
  - override /model/net/regularizers: shared
  - override /model/net/auf: none

task_name: ablation_ms
experiment_name: ablation_ms
tags: [table3, ablation_ms]
