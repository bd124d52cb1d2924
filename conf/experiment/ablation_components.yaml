# @package _global_
# The paper's ablation of components on KITTI 06 (Table 4: ATE of MonoGS, MonoGS + UniDepth, LoD GS
# only, the system without and with loop closure), one job per row (conf/component_rows/). Needs
# the KITTI odometry frames: `giga +experiment=ablation_components data.root=PATH` (PATH/sequences/06,
# PATH/poses/06.txt). `giga-report multirun/<date>/<time>` puts the paper's ATE beside each row.
# `+smoke=small` runs it in small on the embedded street instead.
defaults:
  - /component_rows: with_lc   # the job's row (swept below)
  - override /data: kitti

data:
  sequence: "06"

eval:
  paper_table: components

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      component_rows: monogs,monogs_unidepth,lod_gs_only,without_lc,with_lc
