# @package _global_
# An experiment shipped by a plugin.
defaults:
  - override /tracker: noisy_gt
