# BlendedMVS low-res (768x576): {scan}/blended_images, cams, rendered_depth_maps; split lists in root.
defaults:
  - common/loader@_here_
  - _self_

_target_: mscvp_lit.data.datasets.blendedmvs.BlendedMVSDataModule
root: null
batch_size: 2
crop_mode: center
train_list: training_list.txt
val_list: validation_list.txt
test_list: validation_list.txt
# explicit scan names override the lists
train_scans: null
val_scans: null
test_scans: null
