# gsplat's CUDA rasteriser (pip install 'giga-slam[cuda]'); falls back to renderer=cpu without CUDA.
_target_: giga.renderer.renderers.GsplatRenderer
device: auto  # auto, cuda or cuda:N; the Gaussians are moved there to render
