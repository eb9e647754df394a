# The MSCVP-MVSNet paper's loss (eq. 6), numerically stable; the default for experiments.
# lambda_SF = 10, lambda_C = 80, omega = (0.5, 1, 2) coarse to fine (paper, "Implementation details").
_target_: mscvp_lit.losses.PaperLoss
# one weight per trained level, coarsest first (the paper's omega^1..omega^3); the protocol's level
# reading (conf/protocol/levels) sets as many as it trains
level_weights: [0.5, 1.0, 2.0]
lambda_sf: 10.0
lambda_c: 80.0
# The paper gives no value. 5 is AcfNet's (and older MSCVP variants'); the released script uses 50
# (model/loss=released, or model.loss.focal_gamma=50). With 50 the weight (1 - P_gt)^-50 reaches the cap
# below for any target peak above 0.17, so the focal term is a fixed ~1e4 x cross-entropy. On the
# synthetic main job (seed 42) 5 is better on the depth MAE, which decides (test MAE 22.3 at 5, 100.5 at
# 50, 88.2 with model/loss=released), and on the DTU overall metric (5.63, 5.78, 6.10); on the
# hololens_mini hold-out neither beats the constant-depth oracle in 300 steps (50: 657, 5: 696 at 64x96;
# oracle 559). Table and commands: experiments/README.md, "Focal gamma".
focal_gamma: 5.0
# the focal weight (1 - P_gt)^-gamma is computed in log space and capped here (exact below the cap)
max_focal_weight: 1.0e4
# lower bound of the unimodal target spread, in depth units
min_sigma: 1.0e-3
# ... and in hypothesis intervals (the pixel's spacing of the AUF level's hypotheses; 0: off). The AUF
# spread (alpha_c (1 - f) + beta_c, 9..22 at the start) is in depth units on DTU's millimetre scale; on a
# metres-deep scene the DHS2 band starts 90 mm apart (hololens_mini at 128x192), the target is one-hot,
# 72 % of pixels hit the weight cap and the focal term is cap x cross-entropy (2.6e4; x lambda_sf =
# 2.6e5 against a regression of 2.8e3). One interval keeps the target a distribution over the
# hypotheses the level has: focal term 45 on the same batch (experiments/README.md, "Learning on real
# hand-held frames").
min_sigma_intervals: 1.0
# valid ground truth: mask & depth > min_depth
min_depth: 0.0
# ground truth at each level's size: nearest samples (the paper says nothing; nearest never mixes a
# hole's zeros into a target) | bicubic (the released rule: PIL bicubic, keep > 0; model/loss=released)
gt_pyramid: nearest
# regression term of eq. 6: smooth_l1 (the released code's and CVP-MVSNet's; equal to L1 - 0.5 wherever
# the error exceeds 1 mm) | l1 (the paper's L1 norm, per-pixel mean) | l1_sum (eq. 8 as printed, a sum
# over pixels, which dwarfs lambda_SF and lambda_C). experiments/README.md, "Interpretations".
regression: smooth_l1
