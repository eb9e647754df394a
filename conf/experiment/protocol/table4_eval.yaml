# @package _global_
# Table 4's evaluation (one config for its eight rows, which set only table4.train and table4.eval): the
# checkpoint of table4_train_<train> tested on the DTU evaluation set at 1600x1184 with the paper's
# Levels_E for the coarsest-size label <eval>, in the protocol's level reading (protocol/levels: released
# runs Levels_E levels, resolution_labels one more). The network's plan repeats its last (DHS3) entry for
# the extra finer levels.
# Checkpoint: in a `-m table=table4` sweep, the training job of the same sweep and seed; otherwise pass
# table4.train_dir=<that training run's output dir>.
defaults:
  - dtu

train: false
test: true
table4:
  # the row: training coarsest label (40x32 | 20x16) and evaluation coarsest label (25x18 | 50x37 | 100x74 | 200x148)
  train: ???
  eval: ???
  train_experiment: table4_train_${.train}
  train_dir: ${hydra:sweep.dir}/${.train_experiment}_seed${seed}
ckpt_path: ${table4.train_dir}/checkpoints/last.ckpt

model:
  test_num_levels: ${protocol.table4_test_num_levels.${table4.eval}}

task_name: table4_eval_${table4.train}_${table4.eval}
# spelt out rather than ${task_name}: a table=table4 sweep sets task_name to table4, which would give
# every evaluation row the same name and job dir (table4_seed42)
experiment_name: table4_eval_${table4.train}_${table4.eval}
tags: [table4, "${experiment_name}"]
