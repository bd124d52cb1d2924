# The hash LoD map on a CPU budget, what map=hash_lod (the default) falls back to without CUDA (the
# no-argument run): the paper's map with fewer steps per keyframe and a keyframe adding points only
# where the map does not already draw (about 1/3 of the Gaussians per view). Figures in
# docs/benchmarks.md ("Map"; threads: "Runtime at scale").
defaults:
  - hash_lod
  - _self_

iterations: 2          # steps per keyframe over the window (paper: 100; 3 costs a third more mapping time)
insertion:
  coverage_alpha: 0.5  # add points only where the map renders alpha < 0.5 (or too far behind them)
threads: null          # every core: with OpenMP's idle threads sleeping (giga sets OMP_WAIT_POLICY=PASSIVE) a
                       # second thread helps alone and beside another job
refine_iterations: 150 # final colour refinement (its cost and gain: docs/benchmarks.md, "Foundation")
cpu_fallback: null     # this is the CPU budget
