# @package _global_
# +smoke=small: an experiment in small, to check on a CPU in a minute that it runs and reports (CI runs
# the ablations this way; tests/test_experiments_smoke.py): 24 frames of the embedded street at 160x48
# and no LPIPS, whatever data the experiment names (a sweep over data.sequence runs over numbered
# streets). Its figures mean nothing; the experiment's own settings are otherwise kept.
defaults:
  - override /data: synthetic
data:
  n_frames: 24
  width: 160
  height: 48
eval:
  lpips: false
