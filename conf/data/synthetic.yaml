# Embedded procedural street loop (no files): one lap around a city block with exact poses and z-depth
defaults:
  - /schema/data/synthetic@_here_
  - _self_

_target_: giga.data.synthetic.SyntheticStreet
