# @package _global_
# A run on data=dtu: the full schedule (trainer/default.yaml: 40 epochs, the paper's), the fusion
# thresholds of callbacks/test_export.yaml (the real preset) and the data's point-cloud evaluator,
# unless an experiment or the command line overrides them. Selected by main.yaml from the data choice.
trainer:
  max_epochs: 40
callbacks:
  test_export:
    # the DTU point clouds under data.dtu_gt_root
    evaluator: dtu
