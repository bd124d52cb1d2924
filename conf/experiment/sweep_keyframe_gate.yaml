# @package _global_
# A sweep over the keyframe translation gate: `giga -m +experiment=sweep_keyframe_gate`
# (add hydra/launcher=joblib to run the jobs in parallel).
defaults:
  - override /tracker: gt
hydra:
  sweeper:
    params:
      tracker.min_translation_m: 0.5,1.0,2.0
