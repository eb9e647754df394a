# MSCVP "U^2Net": a long_range UNet (coarsest level and level L-2) and a refine UNet (finer levels)
_target_: mscvp_lit.models.components.unet.LongRangeRefineRegularizers
_partial_: true
