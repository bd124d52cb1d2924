# Native CPU rasteriser (C++/OpenMP, compiled once on first use): the fast choice without CUDA.
defaults:
  - /schema/renderer/cpu@_here_
  - _self_

_target_: giga.renderer.renderers.CpuRenderer
