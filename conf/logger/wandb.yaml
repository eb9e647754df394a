# Offline by default: no account needed; upload later with `wandb sync <run dir>/wandb/offline-run-*`.
wandb:
  _target_: lightning.pytorch.loggers.WandbLogger
  project: mscvp_lit
  name: ${oc.select:experiment_name,${task_name}}
  save_dir: ${paths.output_dir}
  offline: true
  log_model: false
  tags: ${oc.select:tags,[]}
