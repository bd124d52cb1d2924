# OpenCV SIFT (no weights), matched by one L2 distance matrix: Lowe ratio test + mutual check.
_target_: giga.tracking.features.opencv.SIFTFeatures
max_keypoints: 2048
ratio: 0.8                 # Lowe ratio test on L2 distances
contrast_threshold: 0.02
resize_max: 800            # extract at this longer side (null: full size, 1.8x slower, same rotation accuracy on KITTI 06)
