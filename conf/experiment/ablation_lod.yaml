# @package _global_
# Level-of-detail ablation (issue 4, the paper's 411,612 -> 21,342 frustum anchors): 5 levels against
# 1 (Scaffold-GS-like) on a long synthetic street whose views reach far (low buildings, hills 400 m
# out, the sky 1 km out), GT poses and depth. `giga +experiment=ablation_lod` runs both settings
# (a multirun, outputs in multirun/<date>/<time>/0 and /1); compare `frustum_anchors_mean` (per
# level) and `psnr` in each metrics.json. Every new voxel is inserted, as in the paper.
defaults:
  - override /tracker: gt
  - override /depth: gt
  - override /map: hash_lod_cpu
  - override /renderer: cpu

data:
  n_frames: 50
  step_m: 4.0            # a keyframe every frame, 188 m around the block
  building_height: 0.35
  hills_distance: 400.0
  hills_height: 40.0

map:
  coverage_alpha: 0.0    # the paper's insertion: the 1-level map must pay for what it keeps
  iterations: 2
  render_width: 320

eval:
  lpips: false

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      map.levels: 1,5
