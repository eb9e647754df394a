# DHS3, epipolar (CVP-MVSNet): samples pixel_interval source pixels apart along the epipolar line (D^3 = 8),
# by default the data's spacing (epipolar_pixel_interval in conf/main.yaml: 1; 0.5 for real hand-held data;
# 1 where the config is composed without main.yaml);
# train_interval / test_interval: a fixed interval in depth units instead (null: the geometric one;
# the released code trains with 6.8085 mm on DTU, see dhs3_official)
_target_: mscvp_lit.models.components.hypotheses.EpipolarHypotheses
num_hypotheses: 8
pixel_interval: ${oc.select:epipolar_pixel_interval,1.0}
train_interval: null
test_interval: null
solver: least_squares
