# @package _global_
# The paper's appendix table of KITTI devkit drift (t_err %, r_err deg / 100 m over 100-800 m
# segments) without loop closure, KITTI odometry 00-10: 11 jobs. Needs the KITTI odometry frames and
# poses: `giga +experiment=drift_kitti data.root=PATH`. `giga-report multirun/<date>/<time>` puts the
# paper's drift beside each job. `+smoke=small` runs every job in small on embedded streets instead.
defaults:
  - override /data: kitti
  - override /loop: none
  - override /backend: none

eval:
  paper_table: kitti_drift

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      data.sequence: '"00","01","02","03","04","05","06","07","08","09","10"'
