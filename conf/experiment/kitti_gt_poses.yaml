# @package _global_
# KITTI odometry with ground-truth poses; the root comes from $GIGA_KITTI_ROOT or data.root=...
defaults:
  - override /data: kitti
  - override /tracker: gt
  - override /depth: none
data:
  root: ${oc.env:GIGA_KITTI_ROOT,???}
  sequence: "00"
