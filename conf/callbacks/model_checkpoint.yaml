# last.ckpt plus the best checkpoint by validation MAE, under the run's output dir
model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: "epoch{epoch:03d}-step{step:06d}"
  monitor: val/mae
  mode: min
  save_top_k: 1
  save_last: true
  auto_insert_metric_name: false
  every_n_train_steps: null
  save_on_train_epoch_end: null
