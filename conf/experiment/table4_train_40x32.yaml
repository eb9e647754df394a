# @package _global_
# Table 4 (resolution), training "Coarsest Res_T 40x32": the final model trained at 320x256 with
# num_levels 4 (320x256 / 2^3 = 40x32), exactly the protocol of Tables 1-3 (protocol/dtu.yaml).
# Training only: the four evaluation rows table4_eval_40x32_* test its checkpoints/last.ckpt.
defaults:
  - protocol/dtu

test: false

task_name: table4_train_40x32
experiment_name: table4_train_40x32
tags: [table4, table4_train_40x32]
