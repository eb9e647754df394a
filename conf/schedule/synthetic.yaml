# @package _global_
# What a run on the built-in synthetic scenes trains for and fuses with, unless an experiment or the
# command line says otherwise: the main job's CPU schedule (2 epochs of 150 samples, a few minutes on
# 2 cores; after one epoch some seeds are still at twice the error they reach in the second), the DTU
# evaluation of its clouds and the `synthetic` fusion preset, loose enough for a network trained that
# briefly on 64x48 images (its confidence stays near 0.6 and its depth error is a few percent). Selected
# by main.yaml from the data choice (conf/schedule/<data>.yaml).
trainer:
  max_epochs: 2
callbacks:
  test_export:
    fusion: synthetic
    # the generated DTU point-cloud ground truth (data.dtu_gt_root)
    evaluator:
      name: dtu
