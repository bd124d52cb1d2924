# DF-VO-style tracking (GigaSLAM): essential matrix vs homography by GRIC, scale from the depth
# model (or, with depth=none, from the tracker's own triangulated structure), PnP fallback, and
# keyframes by median optical flow. Pick the features with tracker/features=disk_lightglue|xfeat|sift|orb.
defaults:
  - features: disk_lightglue
  - _self_

_target_: giga.tracking.dfvo.tracker.DFVOTracker
min_matches: 30              # fewer matches to the reference: the frame is lost (constant-velocity prediction)
min_inliers: 20              # fewer model inliers: the model is not trusted
stationary_px: 0.5           # parallax (median match displacement with the rotation taken out) below this: no motion
min_parallax_px: 4.0         # less parallax: PnP on the reference's points, which stays the reference (the scale is
                             # neither measured nor updated); the first pair with more sets the monocular unit
max_speed_ratio: 1.3         # a motion faster than this times the recent speed (or, from E, slower than 1/this) is a
                             # jump: PnP instead, else a constant-velocity prediction (.inf: no check)
estimator: usac              # E and H: ransac (OpenCV RANSAC, the reference) | usac (LO-RANSAC with a final polish)
e_threshold_px: 0.2          # E inlier threshold (Sampson distance, px)
e_prob: 0.999
h_threshold_px: 1.0          # homography RANSAC threshold (px)
gric_sigma_px: 0.8           # match noise assumed by GRIC
gric_adaptive_sigma: monocular  # never | monocular | always: GRIC uses the matches' own noise (MAD of E's
                             # residuals) when below gric_sigma_px. Monocular: H there means PnP on the
                             # tracker's own, noisier structure, so H must win only on real degeneracy
min_cheirality_ratio: 0.1    # recoverPose must put more than this fraction of the matches in front of both cameras
min_parallax_deg: 0.3        # triangulated points seen under a smaller angle are not used (depth mostly noise)
structure_threshold_px: 1.0  # matches within this of the final epipolar geometry are triangulated
max_match_depth_m: 65.0      # matches whose prior depth is at least this are dropped (0: keep all)
scale_min_row: 0.3           # scale fit: only keypoints below this fraction of the image height
scale_min_depth_m: 0.0       # scale fit: prior depth range (m)
scale_max_depth_m: 100.0
scale_min_points: 10         # scale fit: fewer consistent points means the fit failed (-> PnP)
scale_threshold: 0.1         # scale fit: relative depth-ratio tolerance of an inlier
pnp_threshold_px: 1.0        # PnP RANSAC reprojection threshold
pnp_iterations: 100
pnp_max_depth_m: 50.0        # PnP uses prior depth up to this
keyframe_flow_px: 24.0       # keyframe when the median LK flow from the last keyframe reaches this (0: off)
keyframe_min_translation: 0.0  # and/or when it moved this far (tracker units: m with depth; 0: off)
keyframe_min_rotation_deg: 0.0 # and/or turned this much (0: off)
keyframe_max_interval: 0       # and/or every this many frames (0: off)
max_lost_frames: 10          # after this many lost frames in a row, restart from the current one
refine_noise_px: 0.3         # matches noisier than this (MAD on the first pair; DISK, ORB ~0.4 px, SIFT ~0.1) are
                             # refined to sub-pixel by Lucas-Kanade (0: always, .inf: never)
window_size: 8               # depth=none: bundle adjustment over this many recent keyframes and their tracks (0: off)
window_fixed: 2              # the oldest ones are held fixed: they keep the gauge and the scale
window_iterations: 5         # Levenberg-Marquardt iterations per keyframe
window_huber_px: 1.5         # robust (Huber) reprojection loss beyond this
window_max_error_px: 3.0     # observations further off leave their track
window_parallax_px: 20.0     # a new window keyframe once this much parallax has built up since the last (px): spaced by
                             # translation, not by the keyframe gate, which fires at every frame in a turn
