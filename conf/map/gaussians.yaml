# Plain explicit 3D Gaussians grown from depth (MonoGS-style, the paper's ablation): no voxels, no LoD, no deduplication.
defaults:
  - /schema/map/gaussians@_here_
  - _self_

_target_: giga.map.gaussians.GaussianMap
device: ${device}
seed: ${seed}
