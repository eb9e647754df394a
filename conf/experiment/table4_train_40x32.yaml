# @package _global_
# Table 4 (resolution), training "Coarsest Res_T 40x32": the final model trained at 320x256, exactly the
# protocol of Tables 1-3 (protocol/dtu.yaml; coarsest 80x64 in the released level reading, which the
# paper labels 40x32, or 40x32 with protocol/levels=resolution_labels).
# Training only: the four evaluation rows table4_eval_40x32_* test its checkpoints/last.ckpt.
defaults:
  - protocol/dtu

test: false

task_name: table4_train_40x32
experiment_name: table4_train_40x32
tags: [table4, table4_train_40x32]
