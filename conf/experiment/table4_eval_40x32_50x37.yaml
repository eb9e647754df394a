# @package _global_
# Table 4 (resolution), row "Coarsest Res_T 40x32 / Coarsest Res_E 50x37 / Levels_E 5": evaluates the
# checkpoint of table4_train_40x32 on the DTU evaluation set at 1600x1184 with a coarsest level of 50x37.
# Published (DTU, mm): mem 7863 MB, runtime 2.550 s per view, acc 0.379, comp 0.278, overall 0.328 (the final model).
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
  train_experiment: table4_train_40x32
  train_dir: ${hydra:sweep.dir}/${.train_experiment}_seed${seed}
ckpt_path: ${table4.train_dir}/checkpoints/last.ckpt

model:
  test_num_levels: ${protocol.table4_test_num_levels.50x37}

task_name: table4_eval_40x32_50x37
experiment_name: table4_eval_40x32_50x37
tags: [table4, table4_eval_40x32_50x37]
