# gsplat's CUDA rasteriser (pip install 'giga-slam[cuda]'); falls back to renderer=cpu without CUDA.
defaults:
  - /schema/renderer/gsplat@_here_
  - _self_

_target_: giga.renderer.renderers.GsplatRenderer
