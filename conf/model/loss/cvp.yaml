# The CVP-MVSNet training loss (CVP_MVSNet/train.py): smooth L1 at every level, equal weights.
_target_: mscvp_lit.losses.CVPLoss
# null: weight 1 at every level (else one weight per level, coarsest first)
level_weights: null
# valid ground truth: mask & depth > 425 (DTU near plane)
min_depth: 425.0
# CVP-MVSNet's dataset resizes the ground truth per level with PIL bicubic (then > 425 is valid)
gt_pyramid: bicubic
regression: smooth_l1
