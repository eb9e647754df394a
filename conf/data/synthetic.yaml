# Built-in synthetic scenes (default): textured primitives with exact depth, DTU-like cameras (mm,
# depth range 425..1065) and 7 lights, generated on first use into ${paths.cache_dir}/synthetic/<key>,
# <key> naming every generation parameter (g<generator version>_seed.._<train>-<val>-<test>_..).
# Train: 5 scenes x 10 views x 3 of the 7 lights = 150 samples at 64x48, batch 1 (sized for a CPU main job;
# set image_size=[128,160] or more for a closer look); val: 1 scene (light 3);
# test: 2 scenes in the DTU evaluation layout, 5 views per sample, with DTU point-cloud ground truth.
defaults:
  - common/loader@_here_
  - _self_

_target_: mscvp_lit.data.datasets.synthetic.SyntheticDataModule
root: ${paths.cache_dir}/synthetic
# the generated DTU point-cloud ground truth (SyntheticDataModule.data_dir / "dtu_gt"; the folder name
# comes from mscvp_lit.data.datasets.synthetic.synthetic_folder_name, so it follows the generator version)
dtu_gt_root: ${.root}/${mscvp_synthetic_folder:${.num_train_scenes},${.num_val_scenes},${.num_test_scenes},${.num_views},${.num_lights},${.image_size[0]},${.image_size[1]},${.scene_seed},${.layout},${.arrangement}}/dtu_gt
num_workers: 0
pin_memory: false
persistent_workers: false
# generated image size [H, W]; K is written at this size
image_size: [48, 64]
image_interpolation: nearest
num_train_scenes: 5
num_val_scenes: 1
num_test_scenes: 2
num_views: 10
num_lights: 7
scene_seed: 0
# tabletop: primitives on one fixed ground inside one fixed backdrop (under the fixed camera arc a pixel's
# depth is nearly the same in every scene: a network can learn it without matching); scattered: random
# positions, ground height, backdrop radius and texture scales, so only parallax tells the depth
# (pretraining for real data: experiments/README.md, "Pretraining that matches")
arrangement: tabletop
# dtu | blendedmvs (default: the top-level synthetic_layout, which BlendedMVS experiments set)
layout: ${oc.select:synthetic_layout,dtu}
train_lights: [0, 3, 6]
val_lights: [3]
validate: full
