# No pose-graph optimisation: keyframe poses stay as tracked.
