# KITTI odometry: root/sequences/NN/image_{camera}/*.png, calib.txt (P0..P3), optional times.txt and root/poses/NN.txt
_target_: giga.data.kitti.KittiOdometry
root: ???
sequence: "00"
camera: auto         # 2 (left colour, the paper's) where image_2 exists, else 0 (left grey), saying so; or 0-3
start: 0
end: null
stride: 1
