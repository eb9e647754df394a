# A generic MVSNet scene folder: images/{v:08d}.jpg|png, cams/{v:08d}_cam.txt, pair.txt, optional
# depths/{v:08d}.pfm. root is one scene or a folder of scenes (each sub-folder with a pair.txt).
_target_: mscvp_lit.data.MVSNetFolderDataModule
root: null
dtu_gt_root: null
batch_size: 1
val_batch_size: null
test_batch_size: 1
num_workers: 2
pin_memory: true
persistent_workers: false
train_views: 3
val_views: 3
test_views: 5
train_resize: null
train_crop: null
val_resize: ${.train_resize}
val_crop: ${.train_crop}
test_resize: null
test_crop: null
crop_mode: top_left
image_interpolation: area
# null: every scene under root
train_scans: null
val_scans: null
test_scans: null
depth_num_planes: 256
on_bad_sample: error
validate: full
shuffle: true
