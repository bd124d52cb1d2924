# Oracle loops from ground-truth poses (ablations: what loop closure could give); needs GT poses.
defaults:
  - /schema/loop/gt_proximity@_here_
  - _self_

_target_: giga.loop.gt_proximity.GroundTruthProximity
