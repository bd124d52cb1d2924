# Bag-of-words loop detection (DBoW2-style, pure Python) with geometric verification; runs on a
# background thread beside tracking. The authors' defaults where they give one.
_target_: giga.loop.dbow.DBoWLoopDetector
vocabulary: null          # a .npz from `giga-vocab` or a DBoW2 .txt (ORB-SLAM's ORBvoc.txt); null: giga's own, cached
vocabulary_k: 10          # built-in vocabulary: branching factor of the tree (DBoW2's usual 10)
vocabulary_depth: 4       # built-in vocabulary: levels (10^4 words at most; trained in seconds)
orb:                      # ORB features of a keyframe, for its words and its verification
  n_features: 500         # per keyframe (authors: 500)
  scale: 0.5              # on half-size images (authors) ...
  min_width: 480          # ... but not below this width: small images keep enough features
  fast_threshold: 20
  n_levels: 3             # pyramid levels (OpenCV's default 8: fewer pairs verify and the worst accepted
                          # pose is twice as far off, docs/benchmarks.md "Loop verification")
top_k: 4                  # best database entries kept per query (authors: top-4)
min_gap: 50               # a match is at least this many keyframes older than the query (authors: 50)
min_score: 0.034          # absolute L1 score gate (authors' value, set for a ~1M-word vocabulary; inert for small ones)
min_relative_score: 0.8   # score / score against the previous keyframe (DBoW2's normalised score; vocabulary-independent)
consecutive_hits: 1       # a candidate must be found by this many consecutive queries (authors: 3). 1: dfvo's
                          # keyframes are 12-15 m apart on straights, so a short revisit (the default street's
                          # 10 m) holds one keyframe and 3 hits can never happen; wrong places are rejected
                          # by the geometric check (inliers, ratio), not by this gate (docs/benchmarks.md,
                          # "Loop detection: precision and recall")
consistency_radius: 3     # ... each within this many keyframes of the previous one's match
nms_radius: 25            # no second loop within this many keyframes of an accepted one, at both ends (authors: 25)
verify:                   # the geometric check of a candidate
  match_ratio: 0.8        # Lowe ratio of the ORB matches
  min_inliers: 30         # fewer PnP / essential-matrix inliers reject the candidate
  min_inlier_ratio: 0.3   # and so does an inlier fraction below this
  ransac_threshold_px: 2.0  # RANSAC reprojection threshold, full-resolution pixels
  ransac_iterations: 1000
  max_depth_m: 50.0       # depth beyond this is not used for PnP (far depth is noisy)
  max_rotation_std_deg: 0.15  # reject a PnP pose whose 1-sigma rotation exceeds this (ill-determined)
  edge_depth_ratio: 0.05  # keypoints whose 3x3 depth spans more than this (relative) are on an edge: not used
asynchronous: true        # detect on a background thread; false: in the caller (deterministic, for tests)
