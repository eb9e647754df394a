# @package _global_
# How many pyramid levels the paper's protocol runs: the released reading (the default; experiments/README.md, "Interpretations", "Pyramid levels").
# The paper's L is the number of pyramid levels the network runs, as the released scripts' nscale:
# "we train 3 different layers", three loss weights omega^1..omega^3 = (0.5, 1, 2), D^1..D^3 for three
# stages, "L=3 in training, L=5 for evaluation", Table 4's Levels_E 6/5/4/3; train.sh trains nscale=3,
# eval.sh evaluates nscale=5. Coarsest levels: 80x64 in training at 320x256, 100x74 at 1600x1184 (the
# paper labels them 40x32 and 50x37: half the sizes this reading produces, the paper's inconsistency).
# The other reading is protocol/levels=resolution_labels.
protocol:
  levels: released
  # Table 4: pyramid levels at test time for each "Coarsest Res_E" label (= the paper's Levels_E)
  table4_test_num_levels: {25x18: 6, 50x37: 5, 100x74: 4, 200x148: 3}

model:
  net:
    num_levels: 3
  test_num_levels: 5
  loss:
    # coarsest first: omega^1 = 0.5, omega^2 = 1 (the AUF level, L-2), omega^3 = 2
    level_weights: [0.5, 1.0, 2.0]
