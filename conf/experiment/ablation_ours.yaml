# @package _global_
# Table 3 (ablation), row "Ours": variance-based DHS2 + epipolar DHS3 ("multi-strategies"), U^2Net and
# AUF, i.e. the default model (conf/model/net/mscvp.yaml) with no component override.
# Published (DTU, mm): acc 0.379, comp 0.278, overall 0.328 (= Table 1 "Ours").
# Interpretation: every Table 3 row keeps the final model's group-wise correlation cost volume, as
# the table varies only the four ticked components (DHS2, DHS3, U^2Net, AUF) and the released
# ablation networks all build GWC volumes; `model/net/cost_volume=variance` gives CVP-MVSNet's
# variance volume instead.
defaults:
  - protocol/dtu

task_name: ablation_ours
experiment_name: ablation_ours
tags: [table3, ablation_ours]
