# @package _global_
# The paper's ablation row "MonoGS" (Table "Ablation experiments of components", KITTI 06): MonoGS on
# RGB alone: direct photometric tracking against plain explicit Gaussians, no depth prior (the map
# grows from the tracker's rendered / initial depths), no loop closure. renderer=gsplat on a GPU.
defaults:
  - override /tracker: photometric
  - override /depth: none
  - override /map: gaussians
  - override /renderer: cpu
  - override /loop: none
  - override /backend: none
