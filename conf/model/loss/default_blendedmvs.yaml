# The loss a run on data=blendedmvs trains with unless model/loss=... says otherwise: the depth-scale-free
# loss (scale_free.yaml); experiments/README.md, Interpretations, "Real-data loss", says why.
defaults:
  - scale_free
