# Two checkpoint callbacks under the run's output dir:
# the best checkpoint by validation MAE (what the app tests after fitting) ...
model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: "epoch{epoch:03d}-step{step:06d}"
  monitor: val/mae
  mode: min
  save_top_k: 1
  # Lightning writes its save_last copy only when a monitored checkpoint is written, i.e. when
  # val/mae improves; last.ckpt is therefore the job of last_checkpoint below
  save_last: false
  auto_insert_metric_name: false
  every_n_train_steps: null
  save_on_train_epoch_end: null
# ... and last.ckpt, the latest state, rewritten after every validation (and every_n_train_steps when
# set): resume with ckpt_path=<run>/checkpoints/last.ckpt; the Table 4 evaluations load it
last_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: last
  monitor: null
  save_top_k: 1
  save_last: false
  enable_version_counter: false
  every_n_train_steps: null
  save_on_train_epoch_end: null
# ... and on_exception.ckpt when fitting stops on an error or an interrupt (removed after a fit that ends
# normally): resume from it with ckpt_path=<run>/checkpoints/on_exception.ckpt
on_exception_checkpoint:
  _target_: mscvp_lit.checkpoints.FitExceptionCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: on_exception
