# @package _global_
# BlendedMVS (paper Section "Results on BlendedMVS"; qualitative only, no table): the final model
# trained on low-resolution BlendedMVS (768x576; 106 training / 7 validation scans from the dataset's
# split lists) and tested on its validation scans with depth-map metrics (BlendedMVS has no
# reference point clouds, so there are no acc/comp numbers to compare).
# Interpretation: the paper's "L=3 in training, L=5 (low-res) / L=6 (high-res) for evaluation" count
# downsamplings as in Table 4: num_levels 4 (coarsest 96x72) and test_num_levels 6 (24x18 at
# 768x576). For the high-resolution set (2048x1536) evaluate the checkpoint with
# `train=false ckpt_path=<run>/checkpoints/last.ckpt data.root=<high-res set> model.test_num_levels=7`.
# Depth ranges come from each view's camera file. Loss weights as protocol/dtu.yaml.
defaults:
  - override /data: blendedmvs
  - override /trainer: default
  - override /callbacks: default

trainer:
  max_epochs: 40

model:
  net:
    num_levels: 4
  test_num_levels: 6
  loss:
    level_weights: [2.0, 2.0, 1.0, 0.5]

data:
  batch_size: 8

task_name: main_blendedmvs
experiment_name: main_blendedmvs
tags: [blendedmvs, main_blendedmvs]
