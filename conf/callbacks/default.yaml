defaults:
  - model_checkpoint
  - progress
  - test_export
  - _self_
