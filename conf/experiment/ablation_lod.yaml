# @package _global_
# Level-of-detail ablation (issue 4, the paper's 411,612 -> 21,342 frustum anchors): 5 levels against
# 1 (Scaffold-GS-like) on a long synthetic street whose views reach far (a 600 m block with 280 m
# straights, low buildings, hills 400 m out, the sky 1 km out), GT poses and depth. `giga
# +experiment=ablation_lod` runs both settings (a multirun, outputs in multirun/<date>/<time>/0 and
# /1); `giga-report multirun/<date>/<time> --figures frustum_anchors_mean,psnr,peak_rss_mb` puts them side
# by side (frustum anchors per level). Every new voxel is
# inserted, as in the paper. The 1-level map draws ~2M Gaussians per view: on a CPU its run takes
# about half an hour, hence one step per keyframe over a window of two.
defaults:
  - override /tracker: gt
  - override /depth: gt
  - override /map: hash_lod_cpu
  - override /renderer: cpu
  - override /loop: none   # the lap ends where it started; loops are not what this compares

data:
  n_frames: 160
  step_m: 4.0            # a keyframe every frame
  building_height: 0.35
  hills_distance: 400.0
  hills_height: 40.0
  block_aspect: 40.0     # a long thin block: the car sees far down each straight

map:
  insertion:
    coverage_alpha: 0.0  # the paper's insertion: the 1-level map must pay for what it keeps
  iterations: 1
  render_width: 320
  refine_iterations: 0

mapping:
  window_recent: 2
  window_random: 0

eval:
  lpips: false

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      map.lod.levels: 5,1
