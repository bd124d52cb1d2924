"""Geometric verification of a loop candidate, giving a metric relative Sim(3) ``match_T_query``.

The query keyframe's ORB features are matched (ratio test + mutual check) against the match
keyframe's 3D structure (``giga.loop.structure``: its depth map under its ORB keypoints, else its
tracker landmarks described with ORB), then:

* PnP-RANSAC, refined by Levenberg-Marquardt on the inliers: the relative pose in the match
  keyframe's units, metric with metric depth. (The reference instead uses the unit-norm
  essential-matrix translation with scale 1.) Unless both keyframes have metric depth (scale 1),
  the Sim(3) scale is the median ratio between the depth PnP predicts for the query's own 3D
  points and their depth in the query: what a loop between keyframes whose units drifted apart
  measures.
* Without any structure in the match keyframe (no depth, no landmarks), the essential matrix
  (RANSAC, cheirality inliers) gives the rotation and the translation direction; its length is the
  caller's ``baseline`` guess (the local keyframe spacing), scale 1. That edge is weaker.

A candidate is rejected below ``min_inliers`` inliers or an inlier ratio below ``min_inlier_ratio``,
and a PnP pose also when it is not determined by its inliers: when the 1-sigma rotation of the
pose (``sigma^2 (J^T J)^-1`` of the reprojection residuals, along its worst direction) exceeds
``max_rotation_std_deg``. Seen from a few metres away, the matches of a revisit often all lie on
facades at one distance, where a rotation trades for a sideways shift: on the synthetic street
such poses passed the inlier gates 0.5-10 m off; with the gate (and 3 ORB levels, keypoints on
depth edges dropped) the accepted ones stay within 0.22 m.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from giga.geometry import hat, inverse, make_pose
from giga.loop.features import KeyframeFeatures
from giga.loop.structure import EDGE_DEPTH_RATIO, LoopView, Structure
from giga.tracker.features.opencv import hamming, ratio_mutual_matches

MIN_SCALE_POINTS = 5


@dataclass(frozen=True)
class VerifySettings:
    """The geometric check of a loop candidate (``loop.verify``)."""

    match_ratio: float = 0.8  # Lowe ratio of the ORB matches (on Hamming distances)
    min_inliers: int = 30  # fewer PnP / essential-matrix inliers reject the candidate (>= 6)
    min_inlier_ratio: float = 0.3  # and so does an inlier fraction below this, of the matches the model was fitted to
    ransac_threshold_px: float = 2.0  # RANSAC reprojection threshold, full-resolution pixels
    ransac_iterations: int = 1000  # PnP-RANSAC iterations
    max_depth_m: float = 50.0  # depth-map points farther than this are not used for PnP (far depth is noisy)
    # reject a PnP pose whose 1-sigma rotation (along its worst direction) exceeds this: not determined by its inliers
    max_rotation_std_deg: float = 0.15
    # keypoints whose 3x3 depth spans more than this (relative) are on a depth edge: not used
    edge_depth_ratio: float = EDGE_DEPTH_RATIO

    def __post_init__(self) -> None:
        if (self.min_inliers < 6 or not 0 <= self.min_inlier_ratio <= 1 or self.ransac_threshold_px <= 0
                or not self.max_rotation_std_deg > 0):
            raise ValueError(f"loop verification needs min_inliers >= 6, 0 <= min_inlier_ratio <= 1 and positive "
                             f"thresholds, got min_inliers={self.min_inliers}, min_inlier_ratio="
                             f"{self.min_inlier_ratio}, ransac_threshold_px={self.ransac_threshold_px}, "
                             f"max_rotation_std_deg={self.max_rotation_std_deg}")


def _no_pixels() -> tuple[np.ndarray, np.ndarray]:
    return np.zeros((0, 2), np.float32), np.zeros((0, 2), np.float32)


@dataclass(frozen=True)
class Verification:
    accepted: bool
    reason: str  # why it was rejected, or the method that accepted it
    match_T_query: np.ndarray | None = None
    inliers: int = 0
    matches: int = 0
    pixels: tuple[np.ndarray, np.ndarray] = field(default_factory=_no_pixels)  # inliers: query, match [n, 2]


def _match(a: KeyframeFeatures, b: KeyframeFeatures, ratio: float) -> np.ndarray:
    if len(a) < 2 or len(b) < 2:
        return np.zeros((0, 2), np.int64)
    return ratio_mutual_matches(hamming(a.descriptors, b.descriptors), ratio)


def _gate(n_inliers: int, n_tried: int, s: VerifySettings) -> Verification | None:
    if n_inliers < s.min_inliers or n_inliers < s.min_inlier_ratio * n_tried:
        return Verification(False, f"{n_inliers} inliers of {n_tried} matches (need {s.min_inliers} and "
                            f"{s.min_inlier_ratio:.0%})", inliers=n_inliers, matches=n_tried)
    return None


def verify(query: LoopView, match: LoopView, settings: VerifySettings = VerifySettings(),
           baseline: float = 1.0) -> Verification:
    """Check that keyframe ``query`` sees the place of keyframe ``match``; on success give ``match_T_query``."""
    s, q, m_struct = settings, query.features, match.structure
    if m_struct is None:
        return _essential(query, match, s, baseline)
    pairs = _match(q, m_struct.features, s.match_ratio)
    if len(pairs) < s.min_inliers:
        return Verification(False, f"{len(pairs)} matches to the {m_struct.source} < {s.min_inliers}",
                            matches=len(pairs))
    obj = m_struct.points[pairs[:, 1]]
    img = q.keypoints[pairs[:, 0]].astype(np.float64)
    K = query.intrinsics.K
    ok, rvec, tvec, inl = cv2.solvePnPRansac(obj, img, K, None, iterationsCount=s.ransac_iterations,
                                             reprojectionError=s.ransac_threshold_px, confidence=0.999,
                                             flags=cv2.SOLVEPNP_EPNP)
    rejected = _gate(0 if not ok or inl is None else len(inl), len(pairs), s)
    if rejected is not None:
        return rejected
    rvec, tvec = cv2.solvePnPRefineLM(obj[inl[:, 0]], img[inl[:, 0]], K, None, rvec, tvec)
    query_T_match = make_pose(cv2.Rodrigues(rvec)[0], tvec[:, 0])
    inl = np.flatnonzero(_reprojection_error(query_T_match, obj, img, K) <= s.ransac_threshold_px)
    rejected = _gate(len(inl), len(pairs), s)  # again under the refined pose: the count reported and drawn
    if rejected is not None:
        return rejected
    rot_std = rotation_uncertainty_deg(query_T_match, obj[inl], img[inl], K)
    if rot_std > s.max_rotation_std_deg:  # e.g. every inlier on one far facade: rotation trades for translation
        return Verification(False, f"pose not determined: rotation 1-sigma {rot_std:.2f} deg > "
                            f"{s.max_rotation_std_deg} ({len(inl)} inliers)", inliers=len(inl), matches=len(pairs))
    match_T_query = inverse(query_T_match)
    match_T_query[:3, :3] *= _relative_scale(query, m_struct, query_T_match, s)
    pixels = (q.keypoints[pairs[inl, 0]], m_struct.features.keypoints[pairs[inl, 1]])
    return Verification(True, f"pnp ({m_struct.source})", match_T_query, len(inl), len(pairs), pixels)


def rotation_uncertainty_deg(query_T_match: np.ndarray, obj: np.ndarray, img: np.ndarray, K: np.ndarray,
                             min_sigma_px: float = 0.5) -> float:
    """1-sigma rotation of a PnP pose along its worst direction, from sigma^2 (J^T J)^-1 over the 6 pose
    parameters (left perturbation), sigma the inliers' reprojection RMS (at least ``min_sigma_px``)."""
    cam = obj @ query_T_match[:3, :3].T + query_T_match[:3, 3]
    x, y, z = cam.T
    fx, fy = K[0, 0], K[1, 1]
    d_proj = np.zeros((len(cam), 2, 3))
    d_proj[:, 0, 0], d_proj[:, 0, 2] = fx / z, -fx * x / z**2
    d_proj[:, 1, 1], d_proj[:, 1, 2] = fy / z, -fy * y / z**2
    d_cam = np.concatenate([-hat(cam), np.broadcast_to(np.eye(3), (len(cam), 3, 3))], axis=2)
    J = (d_proj @ d_cam).reshape(-1, 6)
    residual = _reprojection_error(query_T_match, obj, img, K)
    dof = max(2 * len(cam) - 6, 1)
    sigma2 = max(float(np.sum(residual**2)) / dof, min_sigma_px**2)
    try:
        cov = sigma2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        return float("inf")
    return float(np.degrees(np.sqrt(max(np.linalg.eigvalsh(cov[:3, :3])[-1], 0.0))))


def _reprojection_error(query_T_match: np.ndarray, obj: np.ndarray, img: np.ndarray, K: np.ndarray) -> np.ndarray:
    """[N] pixels; infinite behind the camera."""
    cam = obj @ query_T_match[:3, :3].T + query_T_match[:3, 3]
    proj = cam @ K.T
    err = np.linalg.norm(proj[:, :2] / np.maximum(proj[:, 2:3], 1e-9) - img, axis=1)
    return np.where(cam[:, 2] > 0, err, np.inf)


def _relative_scale(query: LoopView, m_struct: Structure, query_T_match: np.ndarray, s: VerifySettings) -> float:
    """Sim(3) scale of match_T_query: 1 between metric keyframes, else median(predicted / own) query depth."""
    q_struct = query.structure
    if q_struct is None or (q_struct.is_metric and m_struct.is_metric):
        return 1.0
    pairs = _match(q_struct.features, m_struct.features, s.match_ratio)  # 3D-3D correspondences
    if len(pairs) < MIN_SCALE_POINTS:
        return 1.0
    predicted = m_struct.points[pairs[:, 1]] @ query_T_match[:3, :3].T + query_T_match[:3, 3]
    err = _reprojection_error(query_T_match, m_struct.points[pairs[:, 1]],
                              q_struct.features.keypoints[pairs[:, 0]].astype(np.float64), query.intrinsics.K)
    good = err <= s.ransac_threshold_px  # the pose agrees that these are the same point
    if good.sum() < MIN_SCALE_POINTS:
        return 1.0
    return float(np.median(predicted[good, 2] / q_struct.points[pairs[good, 0], 2]))


def _essential(query: LoopView, match: LoopView, s: VerifySettings, baseline: float) -> Verification:
    q, m = query.features, match.features
    pairs = _match(q, m, s.match_ratio)
    if len(pairs) < s.min_inliers:
        return Verification(False, f"{len(pairs)} matches < {s.min_inliers}", matches=len(pairs))
    Kq, Km = query.intrinsics, match.intrinsics
    xq = cv2.undistortPoints(q.keypoints[pairs[:, 0]].reshape(-1, 1, 2).astype(np.float64), Kq.K, None)[:, 0]
    xm = cv2.undistortPoints(m.keypoints[pairs[:, 1]].reshape(-1, 1, 2).astype(np.float64), Km.K, None)[:, 0]
    threshold = s.ransac_threshold_px / np.sqrt(Kq.fx * Kq.fy)  # normalised image units
    E, mask = cv2.findEssentialMat(xm, xq, np.eye(3), cv2.RANSAC, 0.999, threshold)
    if E is None or E.shape != (3, 3):
        return Verification(False, "no essential matrix", matches=len(pairs))
    n_inl, R, t, mask = cv2.recoverPose(E, xm, xq, np.eye(3), mask=mask)
    rejected = _gate(int(n_inl), len(pairs), s)
    if rejected is not None:
        return rejected
    query_T_match = make_pose(R, baseline * t[:, 0] / max(np.linalg.norm(t), 1e-12))
    inl = np.flatnonzero(mask.ravel() > 0)
    return Verification(True, "essential (no structure: baseline from keyframe spacing)", inverse(query_T_match),
                        int(n_inl), len(pairs), (q.keypoints[pairs[inl, 0]], m.keypoints[pairs[inl, 1]]))
