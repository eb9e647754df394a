# A generic MVSNet scene folder: images/{v:08d}.jpg|png, cams/{v:08d}_cam.txt, pair.txt, optional
# depths/{v:08d}.pfm. root is one scene or a folder of scenes (each sub-folder with a pair.txt).
# Source views of another size than their reference are resized to it (K scaled; a centre crop where the
# aspect ratios differ) before the *_resize / *_crop below; python -m mscvp_lit.colmap writes one size.
defaults:
  - common/loader@_here_
  - _self_

_target_: mscvp_lit.data.datasets.mvsnet_folder.MVSNetFolderDataModule
root: null
num_workers: 2
persistent_workers: false
# null: every scene under root
train_scans: null
val_scans: null
test_scans: null
validate: full
