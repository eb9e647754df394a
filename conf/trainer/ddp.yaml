# Lightning DDP. On CPU it uses gloo (trainer.accelerator=cpu trainer.devices=2);
# under SLURM set tasks_per_node = devices (hydra/launcher=slurm does) so Lightning does not spawn.
defaults:
  - default
  - _self_

strategy: ddp
devices: 2
sync_batchnorm: false
use_distributed_sampler: true
