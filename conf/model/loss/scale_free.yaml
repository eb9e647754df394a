# A depth-scale-free loss (mscvp_lit.losses.ScaleFreeLoss), the default for data=blendedmvs and
# data=mvsnet_folder (conf/model/loss/default_<data>.yaml): regression in units of the sample's depth range and a
# cross-entropy on every level against a Laplacian target `target_intervals` hypothesis intervals wide.
# On real hand-held frames the paper's loss (regression in depth units, a focal term at the AUF level
# only) collapses every stage's softmax onto a depth prior within ~30 steps (experiments/README.md,
# "Learning on real hand-held frames", which has the measurements behind these values).
_target_: mscvp_lit.losses.ScaleFreeLoss
# one weight per trained level, coarsest first (the paper's omega)
level_weights: [0.5, 1.0, 2.0]
# |d - d_gt| / depth range, mean over valid pixels, times this
lambda_regression: 10.0
# cross-entropy (focal_gamma = 0) against the unimodal target, times this
lambda_class: 1.0
# the AUF confidence loss mean(-log f)
lambda_c: 1.0
# spread of the target in the pixel's hypothesis intervals: 2. On the held-out real frames, fine-tuned
# from the built-in scenes for 600 steps at 128x192, seed 42 matched with 2 (426 mm, 40 % less error with
# the true sources than with wrong ones; 626 mm with 1), seed 1 did not (677 mm with 2, 647 with 1): the
# mean of the two seeds is lower with 2. Whether a run starts matching within 600 steps depends on the
# order of its training frames (four of ten runs did; experiments/README.md, "Learning on real
# hand-held frames"). The class's own default is 1
target_intervals: 2.0
focal_gamma: 0.0
max_focal_weight: 1.0e4
# the AUF spread (alpha_c (1 - f) + beta_c) is divided by this (the head's beta_init) and widens the
# target by that factor at the AUF level; null: the AUF spread is not used
auf_reference_sigma: 9.0
min_depth: 0.0
