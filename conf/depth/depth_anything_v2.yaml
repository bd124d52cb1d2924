# Depth Anything V2 metric depth via transformers (pip install 'giga-slam[depth]'), weights from the Hugging Face cache.
defaults:
  - /schema/depth/depth_anything_v2@_here_
  - _self_

_target_: giga.depth.depth_anything.DepthAnythingV2
device: ${device}
