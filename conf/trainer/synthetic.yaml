# The main job's schedule on the built-in synthetic scenes: sized for a CPU (a few minutes on 2 cores).
# Paper experiments select trainer=default (40 epochs) through their protocol.
defaults:
  - default
  - _self_

max_epochs: 1
