# KITTI odometry: root/sequences/NN/image_{camera}/*.png, calib.txt (P0..P3), optional times.txt and root/poses/NN.txt
defaults:
  - /schema/data/kitti@_here_
  - _self_

_target_: giga.data.kitti.KittiOdometry
root: ???
