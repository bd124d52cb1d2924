# UniDepth metric depth (GigaSLAM's prior): V2 ViT-L14 at pinned weights; needs the unidepth package (the error says how).
defaults:
  - /schema/depth/unidepth@_here_
  - _self_

_target_: giga.depth.unidepth.UniDepth
device: ${device}
