# Oracle loops from ground-truth poses (ablations: what loop closure could give); needs GT poses.
_target_: giga.loop.gt_proximity.GroundTruthProximity
max_distance_m: 3.0   # keyframes whose true positions are this close revisit a place ...
max_angle_deg: 20.0   # ... when they also look the same way, within this angle
min_gap: 50           # and the match is at least this many keyframes older (as loop=dbow)
nms_radius: 25        # one loop per place pair (as loop=dbow)
