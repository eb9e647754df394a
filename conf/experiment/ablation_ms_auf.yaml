# @package _global_
# Table 3 (ablation), row "CVP-MS-Auf": multi-strategies and AUF at level L-2, one shared 3D UNet.
# Published (DTU, mm): acc 0.321, comp 0.398, overall 0.360.
defaults:
  - protocol/dtu
  - override /model/net/regularizers: shared

task_name: ablation_ms_auf
experiment_name: ablation_ms_auf
tags: [table3, ablation_ms_auf]
