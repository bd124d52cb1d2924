# Plain explicit 3D Gaussians grown from depth (MonoGS-style, the paper's ablation): no voxels, no LoD, no deduplication.
_target_: giga.mapping.gaussians.GaussianMap
render_width: 480            # pixels; height in proportion, never wider than the frame
pixel_subsample: 26          # a Gaussian per 1 in this many valid depth pixels
initial_opacity: 0.5
iterations: 100              # optimiser steps per keyframe over the window
lambda_l1: 0.95
lambda_dssim: 0.0
lambda_depth: 0.05
lambda_iso: 10.0
lambda_smooth: 0.0
lr_means: 0.0016             # metres per step
lr_color: 0.0075
lr_opacity: 0.02
lr_scaling: 0.007
lr_rotation: 0.002
lr_exposure: 0.001          # per-keyframe (log gain, bias); the first keyframe's exposure is fixed
update_batch: 65536          # Gaussians per batch of a loop-closure update
device: ${device}
seed: ${seed}
