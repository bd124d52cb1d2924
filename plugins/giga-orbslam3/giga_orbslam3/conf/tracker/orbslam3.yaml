# ORB-SLAM3 monocular (pyorbslam3, GPL-3.0), from the giga-orbslam3 plugin: its own local mapping and loop closing.
defaults:
  - /schema/tracker/orbslam3@_here_
  - _self_

_target_: giga_orbslam3.tracker.ORBSLAM3Tracker
