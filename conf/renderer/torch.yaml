# Pure-torch reference rasteriser: any device, exact, slow (what the fast renderers are tested against).
_target_: giga.renderer.renderers.TorchRenderer
