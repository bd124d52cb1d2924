# Plain explicit 3D Gaussians grown from depth (MonoGS-style, the paper's ablation): no voxels, no LoD, no deduplication.
_target_: giga.map.gaussians.GaussianMap
render_width: 480            # pixels; height in proportion, never wider than the frame
pixel_subsample: 26          # a Gaussian per 1 in this many valid depth pixels
initial_opacity: 0.5
iterations: 100              # optimiser steps per keyframe over the window
loss:
  l1: 0.95
  dssim: 0.0
  depth: 0.05
  isotropy: 10.0
  smooth: 0.0
lr:                          # Adam's learning rate per parameter group
  means: 0.0016              # metres per step
  color: 0.0075
  opacity: 0.02
  scaling: 0.007
  rotation: 0.002
  exposure: 0.001            # per-keyframe (log gain, bias); the first keyframe's exposure is fixed
update_batch: 65536          # Gaussians per batch of a loop-closure update
device: ${device}
seed: ${seed}
