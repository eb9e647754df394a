# The main job's callbacks: the defaults, with fusion thresholds loose enough for a network trained for
# a few minutes on small synthetic images (its confidence stays near 0.6 and its depth error is a few
# percent). Paper experiments select callbacks=default (the CVP-MVSNet thresholds) through their protocol.
defaults:
  - default
  - _self_

test_writer:
  fusion_overrides:
    conf_threshold: 0.5
    reproj_px: 2.0
    rel_depth: 0.05
    min_views: 2
