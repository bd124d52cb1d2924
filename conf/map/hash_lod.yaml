# GigaSLAM's hierarchical hash LoD map, the paper's exactly: sparse voxel anchors per level, decoded by shared MLPs; map.lod.levels=1 keeps only the finest level and no bands (Scaffold-GS-like).
defaults:
  - /schema/map/hash_lod@_here_
  - _self_

_target_: giga.map.hash_lod.map.HashLoDMap
cpu_fallback: hash_lod_cpu  # a policy of the config: without CUDA, map=hash_lod runs the CPU budget (the class: as asked)
device: ${device}
seed: ${seed}
