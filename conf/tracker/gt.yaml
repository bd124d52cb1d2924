# Ground-truth poses from the dataset (mapping-only experiments); keyframes by camera motion.
defaults:
  - /schema/tracker/gt@_here_
  - _self_

_target_: giga.tracker.ground_truth.GroundTruthTracker
