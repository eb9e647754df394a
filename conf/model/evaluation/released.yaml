# @package model
# Test-time settings of the released eval.sh / eval.py, pulled in by the *_official networks: 5 pyramid
# levels (nscale 5) and batch-statistics BatchNorm (eval.py never calls model.eval()). An experiment or
# model.test_num_levels / model.test_batchnorm on the command line still overrides them.
test_num_levels: 5
test_batchnorm: batch
