# @package _global_
# The paper's KITTI-360 tracking table (Table 2): ATE RMSE of the whole system on the 9 drives, with
# loop closure (loop=dbow) and without (loop=none): 18 jobs of 1,000-14,600 frames. Needs KITTI-360:
# `giga +experiment=gigaslam_kitti360 data.root=PATH` (PATH/data_2d_raw/<drive>, PATH/data_poses).
# `giga-report multirun/<date>/<time>` puts the paper's ATE beside each job. `+smoke=small` runs every
# job in small on embedded streets (street N for drive N) instead.
defaults:
  - override /data: kitti360

eval:
  paper_table: kitti360_tracking

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      data.sequence: 2013_05_28_drive_0000_sync,2013_05_28_drive_0002_sync,2013_05_28_drive_0003_sync,2013_05_28_drive_0004_sync,2013_05_28_drive_0005_sync,2013_05_28_drive_0006_sync,2013_05_28_drive_0007_sync,2013_05_28_drive_0009_sync,2013_05_28_drive_0010_sync
      loop: dbow,none
