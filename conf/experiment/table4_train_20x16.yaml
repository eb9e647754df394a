# @package _global_
# Table 4 (resolution), training "Coarsest Res_T 20x16": the final model trained with a coarsest
# level of 20x16. Training only: the rows table4_eval_20x16_* test its checkpoints/last.ckpt.
# Interpretation: the paper reaches 20x16 by training on LOWER-RESOLUTION INPUT ("the model trained
# with higher resolution input is better than that with lower resolution input"), so this row keeps
# the network (num_levels 4, the paper's L=3) and trains on the DTU training set at its native
# 160x128 instead of the x2 upsampled 320x256: 160x128 / 2^3 = 20x16. (The other reading, 320x256
# with one more level, is `model.net.num_levels=5 model.loss.level_weights=[2,2,2,1,0.5]` on
# table4_train_40x32.) Validation follows the training size (data.val_resize).
defaults:
  - protocol/dtu

test: false
data:
  train_resize: null

task_name: table4_train_20x16
experiment_name: table4_train_20x16
tags: [table4, table4_train_20x16]
