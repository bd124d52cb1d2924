# OpenCV SIFT (no weights), matched by one L2 distance matrix: Lowe ratio test + mutual check.
_target_: giga.tracker.features.opencv.SIFTFeatures
max_keypoints: 2048
ratio: 0.8                 # Lowe ratio test on L2 distances
contrast_threshold: 0.04   # OpenCV's; lower finds more keypoints, slower, no better pose (docs/benchmarks.md, "Feature backends")
resize_max: 720            # extract at this longer side (null: full size, slower, the same KITTI 06 ATE)
