# @package _global_
# Table 4 (resolution), row "Coarsest Res_T 20x16 / Coarsest Res_E 200x148 / Levels_E 3": evaluates the
# checkpoint of table4_train_20x16 on the DTU evaluation set at 1600x1184 with a coarsest level of 200x148.
# Published (DTU, mm): acc 0.531, comp 1.959, overall 1.245 (memory and runtime: the 40x32 row's cell spans both rows).
# Levels: the paper's Levels_E for this row, in the protocol's level reading (protocol/levels: released
# runs Levels_E levels, resolution_labels one more). The network's plan repeats its last (DHS3) entry for
# the extra finer levels.
# Checkpoint: in a `-m table=table4` sweep, the training job of the same sweep and seed; otherwise pass
# table4.train_dir=<that training run's output dir>.
defaults:
  - protocol/dtu

train: false
test: true
table4:
  train_experiment: table4_train_20x16
  train_dir: ${hydra:sweep.dir}/${.train_experiment}_seed${seed}
ckpt_path: ${table4.train_dir}/checkpoints/last.ckpt

model:
  test_num_levels: ${protocol.table4_test_num_levels.200x148}

task_name: table4_eval_20x16_200x148
experiment_name: table4_eval_20x16_200x148
tags: [table4, table4_eval_20x16_200x148]
