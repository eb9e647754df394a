# The loss a run on data=mvsnet_folder trains with unless model/loss=... says otherwise: the depth-scale-free
# loss (scale_free.yaml); experiments/README.md, Interpretations, "Real-data loss", says why.
defaults:
  - scale_free
