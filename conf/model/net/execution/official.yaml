# The *_official networks: the official NCHW / NCDHW layouts, so that training from converted checkpoints
# rounds as the official code does. For evaluation, model/net/execution=default (channels-last on the
# CPU) is about 1.6x faster with the same results within the test-mode fixtures' 2.5e-3 mm.
defaults:
  - default
  - _self_

memory_format: contiguous
