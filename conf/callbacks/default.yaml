defaults:
  - model_checkpoint
  - progress
  - test_writer
  - _self_
