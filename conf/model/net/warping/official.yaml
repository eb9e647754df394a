# the released code: (W-1)/2 normalisation sampled with align_corners=False, float32 projections
_target_: mscvp_lit.models.components.warping.HomographyWarper
align_corners: false
float64_projection: false
