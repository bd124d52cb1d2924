# @package _global_
# The paper's tracking table (Table 1): ATE RMSE of the whole system on KITTI odometry 00-10, with
# loop closure (loop=dbow) and without (loop=none): 22 jobs. Needs the KITTI odometry frames and
# poses: `giga +experiment=gigaslam_kitti data.root=PATH` (PATH/sequences/NN, PATH/poses/NN.txt).
# `giga-report multirun/<date>/<time>` puts the paper's ATE beside each job. `+smoke=small` runs
# every job in small on embedded streets (street NN for sequence NN) instead.
defaults:
  - override /data: kitti

eval:
  paper_table: kitti_tracking

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      data.sequence: '"00","01","02","03","04","05","06","07","08","09","10"'
      loop: dbow,none
