# Ground-truth poses from the dataset (mapping-only experiments); keyframes by camera motion.
_target_: giga.tracker.ground_truth.GroundTruthTracker
min_translation_m: 2.5
min_rotation_deg: 10.0
max_interval: 10
