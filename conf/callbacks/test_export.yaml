# Test-time export: PFM depth/confidence per view, PNG previews, depth-search-range figures (paper Fig. 3b),
# fused point clouds per scan and their metrics (pointcloud_metrics.json).
test_export:
  _target_: mscvp_lit.callbacks.DepthMapExport
  output_dir: ${paths.output_dir}
  # point-cloud evaluation of each fused scan (conf/schedule/<data>.yaml sets the data's name):
  evaluator:
    _target_: mscvp_lit.export.make_evaluator
    # dtu: DTU point clouds under dtu_gt_root (test/acc, comp, overall; none without dtu_gt_root)
    # gt_depth: clouds back-projected from the test set's GT depth (test/gt_acc, ...) | none
    name: gt_depth
    dtu_gt_root: ${oc.select:data.dtu_gt_root,null}
    # DTU evaluation: thinning distance and outlier distance (mm)
    dtu_thin: 0.2
    dtu_max_dist: 20.0
    # GT-depth evaluation: reference cloud size limit, distance cap (null: none)
    gt_max_points: 2000000
    gt_max_dist: null
    seed: ${seed}
  # a fusion preset (mscvp_lit.fusion.FUSION_PRESETS; README "Fusion presets" lists their values):
  #   geometric: cvp, mvsnet, dynamic, synthetic, photos | fusibile: fusibile (Gipuma's fusibile rule, the paper's)
  fusion: cvp
  # settings replacing the preset's, e.g. {conf_threshold: 0.8, min_views: 2}; those of its method:
  #   geometric: conf_threshold, reproj_px, rel_depth, min_views
  #   fusibile: conf_threshold, disp_threshold, min_views, shared_intrinsics, image_rows
  fusion_overrides: null
  # the per-view files
  view_files:
    _target_: mscvp_lit.export.ViewFiles
    # PFM depth and confidence maps
    maps: true
    # camera files, pair list and reference images: `python -m mscvp_lit.export --run-dir <run>` re-fuses
    cameras: true
    images: true
    previews: true
    # the image row of each depth-search-range figure (fraction of the height)
    range_row_fraction: 0.5
    # colour-scale maximum of the error previews (depth units, mm on DTU; the bar reads ">= X mm" there);
    # null: the 95th percentile of each view's errors (the bar's note says which)
    error_vmax: null
  fuse_points: true
  range_figures_per_scan: 1
  fusion_device: auto
  export_gipuma: false
