# @package _global_
# The paper's ablation row "MonoGS + UniDepth": the "MonoGS" row (experiment=monogs) with UniDepth's
# metric depth as the prior of tracking (depth L1) and of map growth.
defaults:
  - /experiment/monogs
  - override /depth: unidepth
