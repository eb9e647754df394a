# AUF head with the other reading of the paper's "alpha_c^2 = 13 and beta_c^2 = 9": the 2 as a square
# rather than the stage index, so alpha_c = sqrt(13), beta_c = sqrt(9) = 3 and sigma starts in [3, 6.6]
# depth units. Not the default (auf=paper): the paper writes every per-stage quantity with the stage as a
# superscript (sigma^l_i = alpha_c^l (1 - f^l_i) + beta_c^l, D^2 = 32, omega^2 = 1) and AUF runs at the
# 2nd stage. experiments/README.md, "Interpretations".
_target_: mscvp_lit.models.components.auf.AUFHead
_partial_: true
scale: 1.0
alpha_init: 3.605551275463989
beta_init: 3.0
