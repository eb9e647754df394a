# @package _global_
# The alternative reading of the paper's pyramid levels (protocol/levels=resolution_labels): L counts
# downsamplings, which is what the paper's resolution labels fit (coarsest 40x32 in training at 320x256
# = 4 levels including the input; 50x37 at 1600x1184 = 6 levels). It has to invent what the paper gives
# for three stages only: a fourth loss weight (the finer refine level gets omega^3 = 2 like the finest)
# and, for Table 2's DHS1 row, a range for a sixth stage (the last, 5, repeats). Table 4's Levels_E
# 6/5/4/3 become 7/6/5/4 levels.
protocol:
  levels: resolution_labels
  table4_test_num_levels: {25x18: 7, 50x37: 6, 100x74: 5, 200x148: 4}

model:
  net:
    num_levels: 4
  test_num_levels: 6
  loss:
    # coarsest first; the AUF level (the 2nd stage, L-2) keeps omega^2 = 1
    level_weights: [0.5, 1.0, 2.0, 2.0]
