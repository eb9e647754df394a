# @package _global_
# A run on data=blendedmvs (and real hand-held frames in its layout): DHS3 samples its 8 hypotheses half a
# source pixel apart instead of one. On short-baseline frames at training resolution one pixel is a wide
# step in depth (about 300 mm at 128x192 on the HoloLens frames, against ~100 mm between the middle
# level's hypotheses), so the finest level's band is wider than the middle level's spacing and an
# unsharpened softmax there adds error instead of removing it (experiments/README.md, "Learning on real
# hand-held frames", "The finest level's spacing"). Selected by main.yaml from the data choice; the
# paper's BlendedMVS row (experiment=main_blendedmvs) keeps one pixel.
epipolar_pixel_interval: 0.5
# and the learning rate warms up linearly over the first 3 epochs (x0.1, x0.4, x0.7, then the paper's
# schedule): fine-tuned from the built-in scenes' weights, the recipe of experiments/README.md then
# matched with seeds 42 and 1 where without the warm-up seed 1 did not
model:
  scheduler:
    _target_: mscvp_lit.models.schedulers.WarmupMultiStepLR
    warmup_epochs: 3
    warmup_start_factor: 0.1
