"""The DF-VO tracker (``tracker=dfvo``): two-view geometry, scale, PnP fallback, keyframe gate.

``two_view`` (E vs H by GRIC, cheirality, triangulation), ``scale`` (depth-ratio consensus),
``pnp`` (3D-2D fallback), ``refine`` (sub-pixel matches by LK), ``flow_gate`` (keyframes) and
``tracker`` (``DFVOTracker``, which ties them together frame by frame).
"""
