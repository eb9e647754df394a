# DTU. Training/validation: CVP-MVSNet "dtu-train-128" layout (K at 160x128), trained at 320x256 by
# nearest x2 upsampling (MSCVP-MVSNet); test: "dtu-test-1200" layout (1600x1200, light 3), top-left
# crop to 1600x1184 (K unchanged). Set data.root (or train_root / test_root) and dtu_gt_root.
_target_: mscvp_lit.data.DTUDataModule
root: null
train_root: null
test_root: null
# folder with Points/stl/stl{N:03d}_total.ply and ObsMask/ (the official DTU evaluation data)
dtu_gt_root: null
batch_size: 4
val_batch_size: null
test_batch_size: 1
num_workers: 4
pin_memory: true
persistent_workers: true
train_views: 3
val_views: 3
test_views: 5
train_resize: [256, 320]
train_crop: null
val_resize: ${.train_resize}
val_crop: ${.train_crop}
test_resize: null
test_crop: [1184, 1600]
crop_mode: top_left
image_interpolation: nearest
# standard MVSNet split: 79 training, 18 validation, 22 evaluation scans
train_scans: [2, 6, 7, 8, 14, 16, 18, 19, 20, 22, 30, 31, 36, 39, 41, 42, 44, 45, 46, 47, 50, 51, 52, 53, 55, 57, 58, 60, 61, 63, 64, 65, 68, 69, 70, 71, 72, 74, 76, 83, 84, 85, 87, 88, 89, 90, 91, 92, 93, 94, 95, 96, 97, 98, 99, 100, 101, 102, 103, 104, 105, 107, 108, 109, 111, 112, 113, 115, 116, 119, 120, 121, 122, 123, 124, 125, 126, 127, 128]
val_scans: [3, 5, 17, 21, 28, 35, 37, 38, 40, 43, 56, 59, 66, 67, 82, 86, 106, 117]
test_scans: [1, 4, 9, 10, 11, 12, 13, 15, 23, 24, 29, 32, 33, 34, 48, 49, 62, 75, 77, 110, 114, 118]
train_lights: [0, 1, 2, 3, 4, 5, 6]
val_lights: ${.train_lights}
test_light: 3
# DTU camera files hold "depth_min depth_interval": depth_max = depth_min + depth_num_planes * interval
depth_num_planes: 256
on_bad_sample: error
# quick: headers and sizes at setup (pixel problems raise when loaded); full: decode everything at setup
validate: quick
shuffle: true
