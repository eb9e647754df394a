# @package _global_
# Table 4, step 1 of 2: the two trainings (coarsest training level 40x32 and 20x16), in parallel with
# a parallel launcher. Step 2 (table4_eval) must use the same hydra.sweep.dir. See table4.yaml.
task_name: table4

hydra:
  sweep:
    subdir: ${experiment_name}_seed${seed}
  sweeper:
    params:
      experiment: table4_train_40x32,table4_train_20x16
