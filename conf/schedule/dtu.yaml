# @package _global_
# A run on data=dtu: fusibile's rule (probability 0.8, disparity 0.13, 3 consistent views: what the paper
# and both released pipelines, CVP-MVSNet's and MSCVP-MVSNet's fusion/fusion.sh, fuse DTU with) and the
# data's point-cloud evaluator, unless an experiment or the command line overrides them
# (callbacks.test_export.fusion=cvp: the CVP-MVSNet python filter); the schedule is trainer/default.yaml's
# (40 epochs, the paper's). Selected by main.yaml from the data choice.
callbacks:
  test_export:
    fusion: fusibile
    # the DTU point clouds under data.dtu_gt_root
    evaluator:
      name: dtu
