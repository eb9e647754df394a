# @package _global_
# Table 4 (resolution), row "Coarsest Res_T 40x32 / Coarsest Res_E 50x37 / Levels_E 5": evaluates the
# checkpoint of table4_train_40x32 on the DTU evaluation set at 1600x1184 with a coarsest level of 50x37.
# Published (DTU, mm): mem 7863 MB, runtime 2.550 s per view, acc 0.379, comp 0.278, overall 0.328 (the final model).
# Everything else: protocol/table4_eval.yaml.
defaults:
  - protocol/table4_eval

table4:
  train: 40x32
  eval: 50x37
