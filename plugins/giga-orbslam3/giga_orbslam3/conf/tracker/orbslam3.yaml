# ORB-SLAM3 monocular (pyorbslam3, GPL-3.0), from the giga-orbslam3 plugin: its own local mapping and loop closing.
_target_: giga_orbslam3.tracker.ORBSLAM3Tracker
vocabulary: null            # ORB-SLAM's ORBvoc.txt, a DBoW2 .txt or giga .npz (giga-vocab -L 6); null: giga's own
fps: 10.0                   # the camera's frame rate, as ORB-SLAM3's settings give it (keyframe spacing)
pace: 1.0                   # each frame takes at least this fraction of the frame interval (1: real time; 0: no wait)
console_log: null           # a file for ORB-SLAM3's own console messages (null: discarded, not mixed into giga's output)
orb:                        # ORB-SLAM3's extractor (its KITTI settings)
  n_features: 2000
  scale_factor: 1.2
  n_levels: 8
  ini_fast: 20
  min_fast: 7
keyframes:                  # giga's keyframes (for its map), as tracker=dfvo makes them
  flow_px: 24.0
  min_translation: 0.0
  min_rotation_deg: 0.0
  max_interval: 0
