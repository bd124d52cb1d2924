# OpenCV SIFT (no weights), matched by one L2 distance matrix: Lowe ratio test + mutual check.
_target_: giga.tracking.features.opencv.SIFTFeatures
max_keypoints: 2048
ratio: 0.8                 # Lowe ratio test on L2 distances
contrast_threshold: 0.04   # 0.02 finds 1.4x the keypoints at 1.2x the time, no better pose on KITTI 06
resize_max: 720            # extract at this longer side (null: full size, 3x slower; 720 keeps KITTI 06 ATE at 0.032 m)
