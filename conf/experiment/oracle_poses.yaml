# @package _global_
# Mapping with ground-truth poses and depth: what the map can do when tracking is perfect.
defaults:
  - override /tracker: gt
  - override /depth: gt
