# KITTI odometry: root/sequences/NN/image_{camera}/*.png, calib.txt (P0..P3), optional times.txt and root/poses/NN.txt
_target_: giga.data.kitti.KittiOdometry
root: ???
sequence: "00"
camera: 0
start: 0
end: null
stride: 1
