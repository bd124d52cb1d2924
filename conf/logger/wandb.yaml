# Weights & Biases, offline unless you set mode=online: nothing leaves the machine by default.
defaults:
  - /schema/logger/wandb@_here_
  - _self_

_target_: giga.callbacks.wandb_logger.WandbLogger
