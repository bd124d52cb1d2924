# @package _global_
# The paper's rendering table (Table 3): PSNR / SSIM / LPIPS of the whole system's map on KITTI
# odometry 00-10, from the keyframes' views: 11 jobs. Needs the KITTI odometry frames:
# `giga +experiment=render_kitti data.root=PATH data.camera=2` (the paper renders the colour
# camera). `giga-report multirun/<date>/<time>` puts the paper's figures beside each job.
# `+smoke=small` runs every job in small on embedded streets instead.
defaults:
  - override /data: kitti

eval:
  paper_table: kitti_rendering

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      data.sequence: '"00","01","02","03","04","05","06","07","08","09","10"'
