# grid normalisation x / ((W-1)/2) - 1 sampled with align_corners=True (pixel centres line up)
_target_: mscvp_lit.models.components.warping.HomographyWarper
align_corners: true
float64_projection: true
