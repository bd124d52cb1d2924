# Any folder of images in name order, with an intrinsics YAML (fx, fy, cx, cy; default root/intrinsics.yaml)
defaults:
  - /schema/data/folder@_here_
  - _self_

_target_: giga.data.folder.ImageFolder
root: ???
