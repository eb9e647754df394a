# @package _global_
# The paper's DTU protocol, shared by every DTU row of Tables 1-4 (paper "Implementation details",
# "Post processing and Metrics"; experiments/README.md, "Interpretations"). The rows themselves only
# swap network components on top of it.
#
# Training: DTU training set (CVP-MVSNet "dtu-train-128") upsampled x2 to 320x256, 1 reference + 2
#   source views, 40 epochs, Adam 1e-3 halved at epochs 10/12/14/20 (model/mscvp.yaml defaults).
#   Batch: the paper uses 16 on 2 GPUs = 8 per device (trainer=ddp trainer.devices=2); the released
#   code trains 8 on one GPU. data.batch_size is per device.
# Pyramid levels, loss weights: protocol/levels (default `released`: 3 levels in training, 5 at
#   1600x1184, omega = (0.5, 1, 2) coarsest first; `protocol/levels=resolution_labels` for 4 / 6).
# Evaluation: 5 views at 1600x1184; BatchNorm with each view's own statistics, as the released eval.py
#   (which never calls model.eval()) and as training at batch size 1 (model.test_batchnorm=running for
#   running statistics).
# Fusion: fusibile's rule (probability 0.8, disparity threshold 0.13, 3 consistent views), as the
#   released fusion scripts run Gipuma's fusibile.
defaults:
  - override /protocol/levels: released
  - override /data: dtu
  - override /trainer: default
  - override /callbacks: default
  - _self_

trainer:
  max_epochs: 40

data:
  batch_size: 8

callbacks:
  test_export:
    fusion: fusibile
