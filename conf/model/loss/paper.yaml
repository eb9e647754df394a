# The MSCVP-MVSNet paper's loss (eq. 6), numerically stable; the default for experiments.
# lambda_SF = 10, lambda_C = 80, omega = (0.5, 1, 2) coarse to fine (paper, "Implementation details").
_target_: mscvp_lit.losses.PaperLoss
# finest level first: omega^3 = 2 (finest), omega^2 = 1 (AUF level), omega^1 = 0.5 (coarsest)
level_weights: [2.0, 1.0, 0.5]
lambda_sf: 10.0
lambda_c: 80.0
# the paper gives no value; the released training script uses 50
focal_gamma: 50.0
# the focal weight (1 - P_gt)^-gamma is computed in log space and capped here (exact below the cap)
max_focal_weight: 1.0e4
# lower bound of the unimodal target spread, in depth units
min_sigma: 1.0e-3
# valid ground truth: mask & depth > min_depth
min_depth: 0.0
