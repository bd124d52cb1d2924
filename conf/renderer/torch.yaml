# Pure-torch reference rasteriser: any device, exact, slow (what the fast renderers are tested against).
defaults:
  - /schema/renderer/torch@_here_
  - _self_

_target_: giga.renderer.renderers.TorchRenderer
