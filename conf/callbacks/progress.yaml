# Rich's progress bar on a terminal; when the output goes to a file or a cluster job log, plain lines:
# every every_n_steps training steps or every_s seconds (step, loss, it/s, ETA), one per validation
progress:
  _target_: mscvp_lit.callbacks.progress.progress_bar
  leave: true
  every_n_steps: 50
  every_s: 60.0
