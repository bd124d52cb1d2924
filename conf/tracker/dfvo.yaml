# DF-VO-style tracking (GigaSLAM): essential matrix vs homography by GRIC, scale from the depth
# model (or, with depth=none, from the tracker's own triangulated structure), PnP fallback, and
# keyframes by median optical flow. Pick the features with tracker/features=NAME (giga-plugins lists them).
defaults:
  - /schema/tracker/dfvo@_here_
  - features: disk_lightglue
  - _self_

_target_: giga.tracker.dfvo.tracker.DFVOTracker
