# Weights & Biases, offline unless you set mode=online: nothing leaves the machine by default.
_target_: giga.callbacks.wandb_logger.WandbLogger
project: giga
mode: offline
entity: null
tags: []
log_every: 10
group: null     # the wandb group; null: a sweep's jobs are grouped by the sweep folder's name
