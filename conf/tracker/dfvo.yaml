# DF-VO-style tracking (GigaSLAM): essential matrix vs homography by GRIC, scale from the depth
# model (or, with depth=none, from the tracker's own triangulated structure), PnP fallback, and
# keyframes by median optical flow. Pick the features with tracker/features=NAME (giga-plugins lists them).
defaults:
  - features: disk_lightglue
  - _self_

_target_: giga.tracker.dfvo.tracker.DFVOTracker
min_matches: 30              # fewer matches to the reference: the frame is lost (constant-velocity prediction)
min_inliers: 20              # fewer model inliers: the model is not trusted
stationary_px: 0.15          # parallax (median match displacement with the rotation taken out) below this: no motion
min_parallax_px: 4.0         # less parallax: PnP on the reference's points, which stays the reference (the scale is
                             # neither measured nor updated); the first pair with more sets the monocular unit
max_speed_ratio: 1.3         # a motion faster than this times the recent speed (or, from E, slower than 1/this) is a
                             # jump: PnP instead, else a constant-velocity prediction (.inf: no check)
max_match_depth_m: 65.0      # matches whose prior depth is at least this are dropped (0: keep all)
max_lost_frames: 10          # after this many lost frames in a row, restart from the current one
refine_noise_px: 0.3         # matches noisier than this (MAD on the first pair; DISK, ORB ~0.4 px, SIFT ~0.1) are
                             # refined to sub-pixel by Lucas-Kanade (0: always, .inf: never)
two_view:                    # E against H by GRIC
  estimator: usac            # E and H: ransac (OpenCV RANSAC, the reference) | usac (LO-RANSAC with a final polish)
  e_threshold_px: 0.2        # E inlier threshold (Sampson distance, px)
  e_prob: 0.999
  h_threshold_px: 1.0        # homography RANSAC threshold (px)
  gric_sigma_px: 0.8         # match noise assumed by GRIC
  gric_adaptive_sigma: monocular  # never | monocular | always: GRIC uses the matches' own noise (MAD of E's
                             # residuals) when below gric_sigma_px. Monocular: H there means PnP on the
                             # tracker's own, noisier structure, so H must win only on real degeneracy
  min_cheirality_ratio: 0.1  # more than this fraction of the matches must lie in front of both cameras within 50 baselines
structure:                   # which matches of a pair become points
  threshold_px: 1.0          # matches within this of the final epipolar geometry are triangulated
  min_parallax_deg: 0.3      # points seen under a smaller angle are not used (depth mostly noise)
scale:                       # the fit of a unit translation's length to the prior depth
  min_row: 0.3               # only keypoints below this fraction of the image height
  min_depth_m: 0.0           # prior depth range (m)
  max_depth_m: 100.0
  min_points: 10             # fewer consistent points means the fit failed (-> PnP)
  threshold: 0.1             # relative depth-ratio tolerance of an inlier
pnp:                         # the fallback motion from the reference's points of known depth
  threshold_px: 1.0          # RANSAC reprojection threshold
  iterations: 100
  max_depth_m: 50.0          # prior depth up to this is used
keyframes:                   # a keyframe when any criterion that is on is met
  flow_px: 24.0              # the median LK flow from the last keyframe reaches this (0: off)
  min_translation: 0.0       # it moved this far (tracker units: m with depth; 0: off)
  min_rotation_deg: 0.0      # it turned this much (0: off)
  max_interval: 0            # every this many frames (0: off)
window:                      # depth=none: bundle adjustment over recent keyframes and their tracks
  size: 12                   # keyframes in the window (0: off)
  fixed: 2                   # the oldest ones are held fixed: they keep the gauge and the scale
  iterations: 5              # Levenberg-Marquardt iterations per keyframe
  huber_px: 1.5              # robust (Huber) reprojection loss beyond this
  max_error_px: 3.0          # observations further off leave their track
  parallax_px: 20.0          # a new window keyframe once this much parallax has built up since the last (px): spaced by
                             # translation, not by the keyframe gate, which fires at every frame in a turn
  focal_sigma: 0.1           # the focal length is refined with the window, under a prior of this relative standard
                             # deviation around the calibration's (0: the calibration is trusted as it is); a percent
                             # off, and every turn adds scale
