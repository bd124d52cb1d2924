# @package _global_
# Level-of-detail ablation (the paper's Table 5: 1 to 5 levels, 411,612 -> 21,342 frustum anchors on
# KITTI 06) on a long synthetic street whose views reach far (a 600 m block with 280 m straights, low
# buildings, hills 400 m out, the sky 1 km out), GT poses and depth (KITTI has no true depth). `giga
# +experiment=ablation_lod` runs the 5 settings (a multirun, outputs in multirun/<date>/<time>/0-4);
# `giga-report multirun/<date>/<time>` puts them side by side with the paper's figures (frustum
# anchors, PSNR; peak memory is the CPU's RSS here, the GPU's there). Every new voxel is inserted, as
# in the paper. The 1-level map draws ~2M Gaussians per view: on a CPU its run takes about half an
# hour, hence one step per keyframe over a window of two.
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

pipeline:
  window_recent: 2
  window_random: 0

eval:
  lpips: false
  paper_table: voxel_hierarchy

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      map.lod.levels: 1,2,3,4,5
