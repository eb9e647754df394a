# @package _global_
# The paper's DTU protocol, shared by every DTU row of Tables 1-4 (paper "Implementation details",
# SPEC sections 5-7). The rows themselves only swap network components on top of it.
#
# Training: DTU training set (CVP-MVSNet "dtu-train-128") upsampled x2 to 320x256, 1 reference + 2
#   source views, 40 epochs, Adam 1e-3 halved at epochs 10/12/14/20 (model/mscvp.yaml defaults).
#   Batch: the paper uses 16 on 2 GPUs = 8 per device (trainer=ddp trainer.devices=2); the released
#   code trains 8 on one GPU. data.batch_size is per device.
# Pyramid levels (interpretation): this project's num_levels counts pyramid levels INCLUDING the
#   input; the paper's "L" counts downsamplings. The paper's coarsest training level is 40x32 at
#   320x256 (L=3) -> num_levels 4; its DTU evaluation uses L=5 at 1600x1184 -> coarsest 50x37
#   -> test_num_levels 6 (Table 4, row "40x32 / 50x37 / 5", is the final model).
#   The released code instead trains nscale=3 (coarsest 80x64) and evaluates nscale=5 (100x74):
#   `model.net.num_levels=3 model.test_num_levels=5` reproduces that reading.
# Loss weights (interpretation): the paper's omega = (0.5, 1, 2) coarse to fine is given for three
#   stages; with four training levels the AUF level (L-2) keeps 1, the coarsest 0.5 and both refine
#   levels 2: finest first [2, 2, 1, 0.5].
defaults:
  - override /data: dtu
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
