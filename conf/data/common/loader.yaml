# Keys every DataModule shares (conf/data/*.yaml extend this; each overrides what differs).
dtu_gt_root: null
batch_size: 1
val_batch_size: null
test_batch_size: 1
num_workers: 4
pin_memory: true
persistent_workers: true
# views per sample, reference included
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
# how K follows a resize: scale (rows 0-1 x the size ratio, the released loaders': the DTU x2 nearest
# upsampling gets 2c) | pixel_centres (c' = s (c + 0.5) - 0.5, exact for integer pixel centres: 2c + 0.5).
# experiments/README.md, "Interpretations", has the measurement behind the default.
intrinsics_convention: scale
depth_num_planes: 256
# error: stop with the file named; skip: leave out the samples that need that file, with a warning
on_bad_sample: error
# quick: headers and sizes at setup (pixel problems raise when loaded); full: decode everything at setup
validate: quick
shuffle: true
