# OpenCV ORB (no weights), matched by one Hamming distance matrix: ratio test + mutual check.
defaults:
  - /schema/tracker/features/orb@_here_
  - _self_

_target_: giga.tracker.features.opencv.ORBFeatures
