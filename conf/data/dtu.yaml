# DTU. Training/validation: CVP-MVSNet "dtu-train-128" layout (K at 160x128), trained at 320x256 by
# nearest x2 upsampling (MSCVP-MVSNet); test: "dtu-test-1200" layout (1600x1200, light 3), top-left
# crop to 1600x1184 (K unchanged). Set data.root (or train_root / test_root) and dtu_gt_root.
defaults:
  - common/loader@_here_
  - _self_

_target_: mscvp_lit.data.datasets.dtu.DTUDataModule
root: null
train_root: null
test_root: null
# folder with Points/stl/stl{N:03d}_total.ply and ObsMask/ (the official DTU evaluation data)
dtu_gt_root: null
batch_size: 4
train_resize: [256, 320]
test_crop: [1184, 1600]
image_interpolation: nearest
train_lights: [0, 1, 2, 3, 4, 5, 6]
val_lights: ${.train_lights}
test_light: 3
# scan numbers per split; null: the standard MVSNet split, 79 training / 18 validation / 22 evaluation
# scans (DTU_TRAIN_SCANS / DTU_VAL_SCANS / DTU_TEST_SCANS in mscvp_lit/data/datasets/dtu.py;
# a folder's own scan_list_<split>.txt comes first), e.g. data.test_scans=[24] for one scan
train_scans: null
val_scans: null
test_scans: null
# DTU camera files hold "depth_min depth_interval": depth_max = depth_min + depth_num_planes * interval
depth_num_planes: 256
