# The LightningModule; the network and the loss are sub-groups (model/net, model/loss). The loss is
# chosen in main.yaml by the data (model/loss=default_<data>), so that it can follow the data.
# Optimiser defaults: the paper's "Implementation details" (Adam 1e-3, lr x0.5 at epochs 10, 12, 14, 20).
# _self_ first: a network config may set the module's test-time defaults (the *_official networks pull in
# model/evaluation/released: 5 levels, as the released eval.sh)
defaults:
  - _self_
  - net: mscvp

_target_: mscvp_lit.models.module.MVSModule
optimizer:
  _target_: torch.optim.Adam
  _partial_: true
  lr: 1.0e-3
  betas: [0.9, 0.999]
  weight_decay: 0.0
scheduler:
  _target_: torch.optim.lr_scheduler.MultiStepLR
  _partial_: true
  milestones: [10, 12, 14, 20]
  gamma: 0.5
# pyramid levels at test time (null: model.net.num_levels, the training value), e.g. 5 at 1600x1184
test_num_levels: null
# BatchNorm at validation and test: batch (each sample's own statistics, as in training at batch size 1
# and as the released eval.py normalises) | running (running statistics; experiments/README.md,
# "Evaluation BatchNorm", has the measurements behind this default)
test_batchnorm: batch
# set by the top-level flag of the same name (false: skip a batch with a non-finite loss, with a warning)
stop_on_nonfinite_loss: ${oc.select:stop_on_nonfinite_loss,true}
thresholds: [2.0, 4.0, 8.0]
unit: mm
# torch.compile the feature extractor and the UNets when training / testing starts (true, or a dict of
# torch.compile options such as {mode: max-autotune}); compilation takes minutes, worth it for long GPU runs
compile: false
