# @package _global_
# Tracking only: no map, no loop closure, no pose graph (the front-end ablation rows).
defaults:
  - override /map: none
  - override /renderer: none
  - override /loop: none
  - override /backend: none
