# GigaSLAM's hierarchical hash LoD map, the paper's exactly: sparse voxel anchors per level, decoded by shared MLPs; map.lod.levels=1 keeps only the finest level and no bands (Scaffold-GS-like).
_target_: giga.map.hash_lod.map.HashLoDMap
lod:
  voxel_sizes: [0.1, 0.25, 1.0, 5.0, 25.0] # metres per level, fine to coarse
  bands: [20.0, 40.0, 80.0, 160.0]         # camera-distance switches between levels, metres
  levels: null                             # use the first `levels` voxel sizes and the first levels-1 bands (null: all)
  band_slack: 0.05                         # a level takes points up to 5 % outside its band
decoder:
  n_offsets: 24                            # Gaussians per anchor
  feature_dim: 32
  appearance_dim: 64                       # per-keyframe appearance embedding (grows with the sequence)
  hidden_dim: 32                           # width of the decoder MLPs
  initial_opacity: 0.1                     # of a new anchor's Gaussians (the reference's)
  base_color: false                        # true: a base colour per Gaussian under the MLP's (giga's; hash_lod_cpu)
insertion:
  pixel_subsample: 26                      # new anchors from 1 in this many valid depth pixels
  patch_offsets: false                     # true: a new anchor's Gaussians start on the pixels around it (giga's; hash_lod_cpu); false: zero offsets, voxel-size scales
  coverage_alpha: 0.0                      # > 0: a keyframe adds points only where the map renders thinner than this (0: every new voxel, the paper)
  fill_landmarks: true                     # depth=none: draw from a depth map interpolated between the tracker's landmarks (false: the landmarks)
  sky_distance: 1000.0                     # metres: invalid pixels of a dense depth map (the synthetic sky) become points this far; 0: off
loss:
  l1: 0.95                                 # colour L1 (after exposure)
  dssim: 0.0                               # paper's D-SSIM term; off in the authors' code
  depth: 0.05                              # L1 to the prior depth
  isotropy: 10.0
  smooth: 0.0                              # paper's edge-aware depth smoothness; off in the authors' code
lr:                                        # Adam's learning rate per parameter group
  offset: 0.01                             # decays exponentially to offset_final over offset_steps steps
  offset_final: 1.0e-4
  offset_steps: 30000
  feature: 0.0075
  scaling: 0.007
  mlp_opacity: 0.002
  mlp_covariance: 0.004
  mlp_color: 0.008
  appearance: 0.05
  base_color: 0.01                         # per-Gaussian base colour logits, with decoder.base_color
  exposure: 0.01                           # per-keyframe exposure (log gain, bias), the first keyframe's fixed
pages:
  resident_anchors: null                   # anchors kept in memory (null: all, the paper); beyond, the farthest go to disk
  distance: 400.0                          # ... but only those farther than this (m) from every camera at work; back within half
                                           # (on a drive that keeps to a smaller area, less: docs/benchmarks.md)
render_width: 480                          # pixels; height in proportion, never wider than the frame
iterations: 100                            # optimiser steps per keyframe over the window
refine_iterations: 1000                    # after the sequence: steps of colour refinement (the reference refines at the end), one random keyframe each; 0: off
update_batch: 65536                        # anchors per batch of a loop-closure update and of export
threads: null                              # torch and rasteriser threads while mapping (null: leave them as they are)
cpu_fallback: hash_lod_cpu                 # without CUDA use this map option (the CPU budget) and say so; null: the paper's budget on the CPU
device: ${device}
seed: ${seed}
