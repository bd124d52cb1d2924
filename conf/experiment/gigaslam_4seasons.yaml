# @package _global_
# The paper's 4Seasons tracking table (Table 2, its right half): ATE RMSE of the whole system on five
# environments, with loop closure (loop=dbow) and without (loop=none): 10 jobs of 11,121-28,999 frames.
# The paper names environments, not recordings: give each its own folder under data.root, holding (or
# linking to) the recording to score, e.g. PATH/office_loop -> recording_2020-03-24_17-36-22, with the
# calibration beside the recordings (PATH/calibration). The paper's frame counts, to pick by: business
# campus 17,280, office loop 15,177, old town 28,999, neighborhood 11,121, city loop 28,424.
# `giga +experiment=gigaslam_4seasons data.root=PATH`; `giga-report multirun/<date>/<time>` puts the
# paper's ATE beside each job. `+smoke=small` runs every job in small on embedded streets instead.
defaults:
  - override /data: fourseasons

eval:
  paper_table: fourseasons_tracking

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      data.sequence: business_campus,office_loop,old_town,neighborhood,city_loop
      loop: dbow,none
