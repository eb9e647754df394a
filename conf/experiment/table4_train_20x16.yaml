# @package _global_
# Table 4 (resolution), training "Coarsest Res_T 20x16": the final model trained with a coarsest
# level of 20x16. Training only: the rows table4_eval_20x16_* test its checkpoints/last.ckpt.
# Interpretation: the paper reaches 20x16 by training on LOWER-RESOLUTION INPUT ("the model trained
# with higher resolution input is better than that with lower resolution input"), so this row keeps
# the network (the protocol's level count) and trains on the DTU training set at its native 160x128
# instead of the x2 upsampled 320x256: half the coarsest size of table4_train_40x32 in either level
# reading. (The other reading, 320x256 with one more level, is e.g. `model.net.num_levels=4
# model.loss.level_weights=[0.5,1,2,2]` on table4_train_40x32.) Validation follows the training size
# (data.val_resize).
defaults:
  - protocol/dtu

test: false
data:
  train_resize: null

task_name: table4_train_20x16
experiment_name: table4_train_20x16
tags: [table4, table4_train_20x16]
