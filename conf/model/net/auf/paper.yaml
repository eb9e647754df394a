# AUF head with the paper's constants ("Implementation details": alpha_c^2 = 13, beta_c^2 = 9, from AcfNet):
# sigma = alpha_c * (1 - f) + beta_c, both learned and initialised to those values, so sigma starts in
# [9, 22] depth units (mm on DTU). The default model's; auf=released has the released code's constants.
_target_: mscvp_lit.models.components.auf.AUFHead
_partial_: true
scale: 1.0
alpha_init: 13.0
beta_init: 9.0
