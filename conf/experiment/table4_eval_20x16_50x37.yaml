# @package _global_
# Table 4 (resolution), row "Coarsest Res_T 20x16 / Coarsest Res_E 50x37 / Levels_E 5": evaluates the
# checkpoint of table4_train_20x16 on the DTU evaluation set at 1600x1184 with a coarsest level of 50x37.
# Published (DTU, mm): acc 0.371, comp 0.328, overall 0.349 (memory and runtime: the 40x32 row's cell spans both rows).
# Everything else: protocol/table4_eval.yaml.
defaults:
  - protocol/table4_eval

table4:
  train: 20x16
  eval: 50x37
