defaults:
  - model_checkpoint
  - progress
  - test_export
  - validation_previews
  - _self_
