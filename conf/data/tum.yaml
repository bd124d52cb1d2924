# TUM RGB-D: root[/sequence] with rgb.txt, optional depth.txt and groundtruth.txt; freiburg1/2/3 intrinsics from the folder name unless fx fy cx cy are set
defaults:
  - /schema/data/tum@_here_
  - _self_

_target_: giga.data.tum.TumRgbd
root: ???
