# @package _global_
# Table 4, step 2 of 2: the eight evaluations of the checkpoints that table4_train wrote into the SAME
# hydra.sweep.dir (pass it explicitly: hydra.sweep.dir=<dir of step 1>). See table4.yaml.
task_name: table4

hydra:
  sweep:
    subdir: ${experiment_name}_seed${seed}
  sweeper:
    params:
      experiment: >-
        table4_eval_40x32_25x18,table4_eval_20x16_25x18,
        table4_eval_40x32_50x37,table4_eval_20x16_50x37,
        table4_eval_40x32_100x74,table4_eval_20x16_100x74,
        table4_eval_40x32_200x148,table4_eval_20x16_200x148
