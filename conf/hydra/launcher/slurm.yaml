# SLURM through hydra-submitit-launcher: `python -m mscvp_lit -m table=table3 hydra/launcher=slurm trainer=gpu`.
# One SLURM job per sweep job. Lightning must not start processes itself: SLURM starts one task per
# device (tasks_per_node = trainer.devices) and Lightning's SLURMEnvironment reads the ranks from it.
# So trainer.devices must be an integer (trainer=gpu: 1, trainer=ddp: 2), not "auto".
# Everything submitit writes (sbatch scripts, pickled jobs, logs) goes under the sweep dir.
defaults:
  - submitit_slurm

submitit_folder: ${hydra.sweep.dir}/.submitit/%j
# minutes; a 40-epoch DTU training at 320x256 takes about a day on one recent GPU (see experiments/README.md)
timeout_min: 2880
nodes: ${trainer.num_nodes}
tasks_per_node: ${trainer.devices}
gpus_per_node: ${trainer.devices}
cpus_per_task: 8
mem_gb: 64
# site-specific: set on the command line, e.g. hydra.launcher.partition=gpu hydra.launcher.account=myproj
partition: null
account: null
qos: null
constraint: null
# run at most this many sweep jobs at the same time
array_parallelism: 16
# pre-empted or timed-out jobs are not resubmitted (resume by hand with ckpt_path=<run>/checkpoints/last.ckpt)
max_num_timeout: 0
setup: null
