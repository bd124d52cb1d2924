# The dataset's own depth (synthetic, TUM RGB-D): an oracle for mapping experiments.
defaults:
  - /schema/depth/gt@_here_
  - _self_

_target_: giga.depth.ground_truth.GroundTruthDepth
