# The released MSCVP-MVSNet training loss (train_final.py), its numerics included: double softmax in the
# focal loss, (1 - p)^-50 focal weight (overflows to inf from a random start), double sigmoid in the
# confidence loss, focal mean over all pixels. Meant for fine-tuning from a pretrained checkpoint and for
# reproducing the official numbers; use model/loss=paper to train from scratch.
_target_: mscvp_lit.losses.ReleasedLoss
# coarsest first (train_final.py lists them finest first: 2.0, 1.0, 0.5)
level_weights: [0.5, 1.0, 2.0]
focal_gamma: 50.0
# AUF level: focal * lambda_focal + smooth_l1 * lambda_regression_auf + confidence * lambda_confidence
lambda_focal: 1.0
lambda_regression_auf: 1.0
lambda_confidence: 80.0
# valid ground truth: mask & depth > 0
min_depth: 0.0
# the released dataset resizes the ground truth per level with PIL bicubic and keeps what is > 0
gt_pyramid: bicubic
# train_final.py: --loss_function sl1 (its default)
regression: smooth_l1
