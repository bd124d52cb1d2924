# KITTI-360: root/data_2d_raw/<drive>/image_0{camera}/data_rect, root/calibration/perspective.txt, root/data_poses/<drive>/cam0_to_world.txt
defaults:
  - /schema/data/kitti360@_here_
  - _self_

_target_: giga.data.kitti360.Kitti360
root: ???
