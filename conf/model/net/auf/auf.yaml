# AUF head at level L-2 (SPEC 4): sigma = scale * (alpha_c * (1 - f) + beta_c); in_channels from the plan
_target_: mscvp_lit.models.components.auf.AUFHead
_partial_: true
scale: 5.0
alpha_init: 1.0
beta_init: 1.0
