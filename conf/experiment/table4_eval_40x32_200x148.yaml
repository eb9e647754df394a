# @package _global_
# Table 4 (resolution), row "Coarsest Res_T 40x32 / Coarsest Res_E 200x148 / Levels_E 3": evaluates the
# checkpoint of table4_train_40x32 on the DTU evaluation set at 1600x1184 with a coarsest level of 200x148.
# Published (DTU, mm): mem 7861 MB, runtime 2.366 s per view, acc 0.375, comp 0.530, overall 0.452.
# Everything else: protocol/table4_eval.yaml.
defaults:
  - protocol/table4_eval

table4:
  train: 40x32
  eval: 200x148
