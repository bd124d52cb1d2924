# OpenCV ORB (no weights), matched by one Hamming distance matrix: ratio test + mutual check.
_target_: giga.tracker.features.opencv.ORBFeatures
max_keypoints: 3000
ratio: 0.8                 # ratio test on Hamming distances
fast_threshold: 10
n_levels: 4                # pyramid levels (scale 1.2 each): fewer, finer keypoints than OpenCV's 8
resize_max: null           # extract at this longer image side (null: full size); keypoints stay in frame pixels
