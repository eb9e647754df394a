# The loss a run on data=synthetic trains with unless model/loss=... says otherwise: the paper's (eq. 6).
defaults:
  - paper
