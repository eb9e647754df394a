# AUF head with the released code's constants (MSCVP-MVSNet models/cvp_gwc_acf_range2_final.py): sigma = 5 * (alpha_c * (1 - f) + beta_c), alpha_c and
# beta_c learned, initialised to 1, so sigma starts in [5, 10] mm; the *_official networks use it.
_target_: mscvp_lit.models.components.auf.AUFHead
_partial_: true
scale: 5.0
alpha_init: 1.0
beta_init: 1.0
