# Native CPU rasteriser (C++/OpenMP, compiled once on first use): the fast choice without CUDA.
_target_: giga.renderer.renderers.CpuRenderer
