# DHS1 at a finer stage (Table 2 row "DHS1"): num_hypotheses samples over a hand-set range around the
# upsampled depth; ranges: full width per stage, indexed by stage (stage 2, the entry after the coarsest,
# 40; stage 3 20, ...; paper: "[40, 20, 10, 5] from 2nd to 5th stage", finer stages repeat the last)
_target_: mscvp_lit.models.components.hypotheses.UniformAroundDepth
num_hypotheses: 32
ranges: [40.0, 20.0, 10.0, 5.0]
