# DHS3 exactly as released: a fixed 6.8085 mm interval while training and the official epipolar solve
defaults:
  - dhs3
  - _self_

train_interval: 6.8085
solver: official
# the released one-pixel spacing, whatever the data's epipolar_pixel_interval
pixel_interval: 1.0
