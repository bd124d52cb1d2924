# @package _global_
# Tune the DF-VO tracker's keyframe gate and parallax threshold for ATE with Optuna (pip install
# 'giga-slam[cluster]'): `giga +experiment=tune_tracker` runs 20 trials of tracking only (SIFT, no
# depth model, no map) on the embedded street; point it at real data with data=kitti data.root=...
# Each trial is a run folder; optimization_results.yaml in the sweep's folder holds the best settings.
defaults:
  - override /hydra/sweeper: optuna
  - override /tracker/features: sift
  - override /depth: none
  - override /map: none
  - override /renderer: none
  - override /loop: none
  - override /backend: none

eval:
  objective: ate_rmse_m    # what each trial returns to the sweeper

hydra:
  mode: MULTIRUN
  sweeper:
    direction: minimize
    n_trials: 20
    n_jobs: 1
    max_failure_rate: 1.0  # a trial that fails is recorded as failed and the study goes on
    sampler:
      seed: 0
    params:
      tracker.keyframes.flow_px: interval(8.0, 48.0)
      tracker.min_parallax_px: interval(2.0, 8.0)
