# @package _global_
# BlendedMVS (paper Section "Results on BlendedMVS"; qualitative only, no table): the final model
# trained on low-resolution BlendedMVS (768x576; 106 training / 7 validation scans from the dataset's
# split lists) and tested on its validation scans with depth-map metrics (BlendedMVS has no
# reference point clouds, so there are no acc/comp numbers to compare).
# Levels: the paper's "L=3 in training, L=5 (low-res) / L=6 (high-res) for evaluation", in the
# protocol's level reading (protocol/levels, default released: 3 levels in training, 5 at 768x576).
# For the high-resolution set (2048x1536) evaluate the checkpoint with
# `train=false ckpt_path=<run>/checkpoints/last.ckpt data.root=<high-res set> model.test_num_levels=6`.
# Depth ranges come from each view's camera file. Loss weights as protocol/dtu.yaml.
defaults:
  - override /protocol/levels: released
  - override /data: blendedmvs
  # the paper's loss, as the paper trains (data=blendedmvs alone defaults to model/loss=scale_free)
  - override /model/loss: paper
  - override /trainer: default
  - override /callbacks: default

trainer:
  max_epochs: 40

data:
  batch_size: 8
# the paper's DHS3 spacing (data=blendedmvs alone samples 0.5 pixel apart, conf/schedule/blendedmvs.yaml)
epipolar_pixel_interval: 1.0
# from scratch, as the paper trains (data=blendedmvs alone starts from the packaged pretraining)
init_from: null
# debug=smoke stands in synthetic scenes written in the BlendedMVS layout, so that its loader runs
synthetic_layout: blendedmvs

task_name: main_blendedmvs
experiment_name: main_blendedmvs
tags: [blendedmvs, main_blendedmvs]
