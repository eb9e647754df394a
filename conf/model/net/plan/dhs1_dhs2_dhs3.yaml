# Table 2 row "DHS1+DHS2+DHS3": the final model's plan
defaults:
  - mscvp
  - _self_
