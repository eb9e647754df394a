# @package _global_
# Table 4 (resolution), row "Coarsest Res_T 40x32 / Coarsest Res_E 100x74 / Levels_E 4": evaluates the
# checkpoint of table4_train_40x32 on the DTU evaluation set at 1600x1184 with a coarsest level of 100x74.
# Published (DTU, mm): mem 6935 MB, runtime 2.483 s per view, acc 0.360, comp 0.311, overall 0.335.
# Everything else: protocol/table4_eval.yaml.
defaults:
  - protocol/table4_eval

table4:
  train: 40x32
  eval: 100x74
