# @package _global_
# Table 4 (resolution), row "Coarsest Res_T 40x32 / Coarsest Res_E 25x18 / Levels_E 6": evaluates the
# checkpoint of table4_train_40x32 on the DTU evaluation set at 1600x1184 with a coarsest level of 25x18.
# Published (DTU, mm): mem 6809 MB, runtime 2.543 s per view, acc 0.372, comp 0.292, overall 0.332.
# Everything else: protocol/table4_eval.yaml.
defaults:
  - protocol/table4_eval

table4:
  train: 40x32
  eval: 25x18
