# The dataset's own depth (synthetic, TUM RGB-D): an oracle for mapping experiments.
_target_: giga.depth.ground_truth.GroundTruthDepth
