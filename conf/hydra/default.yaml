# @package hydra
run:
  dir: outputs/${task_name}/runs/${now:%Y-%m-%d_%H-%M-%S}
sweep:
  dir: outputs/${task_name}/multiruns/${now:%Y-%m-%d_%H-%M-%S}
  subdir: ${hydra.job.num}
job:
  name: mscvp_lit
  chdir: false
# at the end of every multirun: a row per job (ok / failed: first line of its error / not run), the
# command that reruns only the rows that are not ok, and exit status 1 when one is not ok
callbacks:
  sweep_report:
    _target_: mscvp_lit.app.sweep_report.SweepReport
  # whether a single run's dir was there before Hydra made it (a run that stops at start-up removes
  # only a dir made for it)
  run_dir_probe:
    _target_: mscvp_lit.app.run_guards.RunDirProbe
# the app writes the run's .hydra/ record itself once the run has passed its start-up checks
# (mscvp_lit.app.run_guards.write_run_record), so that a refused run leaves an earlier record as it was
output_subdir: null
job_logging:
  root:
    level: WARNING
  handlers:
    # the log file is opened at its first record: a run refused at start-up creates none
    file:
      delay: true
help:
  app_name: mscvp_lit
  header: |
    mscvp_lit: train, test and evaluate MSCVP-MVSNet (multi-view stereo) with PyTorch Lightning.

    Usage: python -m mscvp_lit [group=option ...] [key=value ...]
           python -m mscvp_lit -m table=<table> [...]    (a paper table as a sweep)
  footer: |
    Examples:
      python -m mscvp_lit                                        the main job on built-in synthetic scenes
      python -m mscvp_lit debug=smoke                            a tiny run of anything (add to any command)
      python -m mscvp_lit experiment=ablation_ms_u2net data.root=/data/dtu data.dtu_gt_root=/data/dtu_gt
      python -m mscvp_lit data=blendedmvs data.root=/data/blendedmvs
      python -m mscvp_lit data=mvsnet_folder data.root=/data/scene train=false ckpt_path=model.ckpt
      python -m mscvp_lit init_from=converted.ckpt model/net=mscvp_official data=dtu data.root=...

    `--cfg job` prints the composed configuration, `--cfg job --resolve` with values filled in;
    conf/data/*.yaml documents every data key. Hydra's own options: --hydra-help.
  template: |
    ${hydra.help.header}
    == Flags (key=value) ==
      train=true|false       fit the model (default true)
      test=true|false        test it afterwards: depth metrics, fused point clouds, DTU metrics
      ckpt_path=PATH         resume training from a Lightning checkpoint, or evaluate it (train=false)
      init_from=PATH         start from these weights only (fine-tuning; init_strict=false to relax)
      seed=INT               seed of everything (default 42)
      stop_on_nonfinite_loss=true|false   stop on a NaN loss (false: skip the batch)
      data.root=PATH         the dataset (data=dtu | blendedmvs | mvsnet_folder); hydra.run.dir=DIR

    == Groups (group=option) ==
    $APP_CONFIG_GROUPS

    ${hydra.help.footer}
