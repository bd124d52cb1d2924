# KITTI-360: root/data_2d_raw/<drive>/image_0{camera}/data_rect, root/calibration/perspective.txt, root/data_poses/<drive>/cam0_to_world.txt
_target_: giga.data.kitti360.Kitti360
root: ???
sequence: "2013_05_28_drive_0000_sync"
camera: 0
start: 0
end: null
stride: 1
