# Embedded procedural city drive (no files): kilometres through a grid of blocks, exact poses and z-depth
defaults:
  - /schema/data/synthetic_city@_here_
  - _self_

_target_: giga.data.synthetic_city.SyntheticCity
