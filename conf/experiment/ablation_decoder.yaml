# @package _global_
# giga's additions to the paper's map, each alone and all together (issue 13): on the embedded
# street with GT poses and depth and the CPU step budget (map=hash_lod_cpu's 2 steps per keyframe,
# 150 refinement steps), the paper's map (map_additions=none) against each addition alone
# (patch_offsets, base_color, initial_opacity, exposure, coverage) and all of them (what
# map=hash_lod_cpu ships). `giga +experiment=ablation_decoder` runs the 7 jobs (a multirun);
# `giga-report multirun/<date>/<time> --figures psnr,psnr_novel,map.n_anchors,map.s_per_iteration`
# tabulates them. Figures: docs/benchmarks.md ("giga's additions to the paper's map").
defaults:
  - /map_additions: all      # the job's setting (swept below)
  - override /tracker: gt
  - override /depth: gt
  - override /map: hash_lod_cpu
  - override /renderer: cpu
  - override /loop: none     # the map, not the loop, is what this compares

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      map_additions: none,patch_offsets,base_color,initial_opacity,exposure,coverage,all
