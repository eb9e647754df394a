# @package _global_
# Recipe (not a paper row): the pretraining for real data. The built-in scenes in the `scattered`
# arrangement (primitives throughout the depth range, random ground, backdrop and texture scales:
# only parallax tells the depth; the default `tabletop` scenes can be solved from the pixel position
# alone, and a network trained on them ignores its source views), 15 training scenes x 10 views x 3
# lights at 64x48, 2 epochs (900 steps), the scale-free loss. Its checkpoint is what real-data
# fine-tuning starts from: `python -m mscvp_lit data=blendedmvs data.root=... init_from=RUN/checkpoints/last.ckpt`
# (experiments/README.md, "Pretraining that matches").
defaults:
  - override /model/loss: scale_free

data:
  arrangement: scattered
  num_train_scenes: 15
# the DTU evaluation of these scenes is not what the run is for
test: false

task_name: pretrain_matching
experiment_name: pretrain_matching
tags: [pretrain_matching]
