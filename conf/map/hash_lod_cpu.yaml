# The hash LoD map on a CPU budget, what map=hash_lod (the default) falls back to without CUDA (the
# no-argument run): the paper's map with fewer steps per keyframe, and giga's additions that make a
# few steps go far: a new anchor drawn at once on the pixels that made it (patch offsets and base
# colours), and a keyframe adding points only where the map does not already draw. Each addition
# alone and together: +experiment=ablation_decoder; figures in docs/benchmarks.md ("Map"; threads:
# "Runtime at scale").
defaults:
  - hash_lod
  - _self_

iterations: 2          # steps per keyframe over the window (paper: 100; 2 against 3: docs/benchmarks.md,
                       # "CPU rasteriser at the CPU's vector width")
insertion:
  coverage_alpha: 0.5  # add points only where the map renders alpha < 0.5 (or too far behind them)
  patch_offsets: true  # a new anchor's Gaussians on the pixels around it, each about as wide as their gap
decoder:
  base_color: true     # ... in those pixels' colours, under the MLP's
  initial_opacity: 0.5 # the reference's 0.1 starts its stacked offsets faint; these start on pixels
lr:
  exposure: 0.001      # slower than the reference's: fast exposures soak up what few steps must teach the colours
threads: null          # every core: with OpenMP's idle threads sleeping (giga sets OMP_WAIT_POLICY=PASSIVE) a
                       # second thread helps alone and beside another job
refine_iterations: 150 # final colour refinement (its cost and gain: docs/benchmarks.md, "Foundation")
cpu_fallback: null     # this is the CPU budget
