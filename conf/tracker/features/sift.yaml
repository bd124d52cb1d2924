# OpenCV SIFT (no weights), matched by one L2 distance matrix: Lowe ratio test + mutual check.
defaults:
  - /schema/tracker/features/sift@_here_
  - _self_

_target_: giga.tracker.features.opencv.SIFTFeatures
