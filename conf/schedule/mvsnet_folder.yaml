# @package _global_
# A run on data=mvsnet_folder (your own photos, python -m mscvp_lit.colmap): DHS3 samples its 8 hypotheses half a
# source pixel apart instead of one. On short-baseline frames at training resolution one pixel is a wide
# step in depth (about 300 mm at 128x192 on the HoloLens frames, against ~100 mm between the middle
# level's hypotheses), so the finest level's band is wider than the middle level's spacing and an
# unsharpened softmax there adds error instead of removing it: the same trained weights give 299
# mm half a pixel apart against 371 one pixel apart on held-out frames (experiments/README.md, "Learning on real
# hand-held frames", "The finest level's spacing"). Selected by main.yaml from the data choice.
epipolar_pixel_interval: 0.5
# A training starts from the packaged pretraining (mscvp_lit/weights/pretrain_matching.json: the default
# network trained on the scattered built-in scenes, where only parallax tells the depth); from random
# weights most 600-step trainings on real frames learned a depth prior instead of matching
# (experiments/README.md, "Pretraining that matches"). init_from=null trains from scratch, init_from=PATH
# starts from other weights; a resume (ckpt_path=) or another network leaves it out.
init_from: packaged:pretrain_matching
# Own photos fuse with the `photos` preset (confidence >= 0.6, 1 px, 1 %, 2 agreeing sources): on 71
# hand-held frames it keeps 14 % of the views' pixels at about the depth maps' own accuracy (median 81 mm
# from the sensor surface), where the CVP filter (`cvp`, 0.9 / 0.5 px / 3) kept 0.04 % (experiments/README.md,
# "A dense cloud from own photos"); callbacks.test_export.fusion=cvp for the few most confident points.
callbacks:
  test_export:
    fusion: photos
