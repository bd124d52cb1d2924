# @package hydra.launcher
# A SLURM cluster through submitit (pip install 'giga-slam[cluster]'): one job per sweep point, each on
# one GPU node share. `giga -m +experiment=gigaslam_kitti data.root=... hydra/launcher=slurm
# hydra.launcher.partition=NAME`; hydra/launcher=submitit_local runs the same jobs on this machine.
defaults:
  - submitit_slurm

timeout_min: 720          # the longest KITTI-360 drive maps in a few hours on one GPU
nodes: 1
tasks_per_node: 1
cpus_per_task: 8          # tracking, mapping and loop detection run beside each other
gpus_per_node: 1
mem_gb: 64
partition: null           # the cluster's partition (null: its default)
array_parallelism: 32     # jobs of one sweep running at once
