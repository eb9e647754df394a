# @package _global_
# A run on data=mvsnet_folder: the full schedule (trainer/default.yaml: 40 epochs, the paper's) and the fusion
# thresholds of callbacks/test_writer.yaml (the real preset), unless an experiment or the command line
# overrides them. Selected by main.yaml from the data choice.
trainer:
  max_epochs: 40
