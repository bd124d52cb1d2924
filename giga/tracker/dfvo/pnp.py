"""Pose from 3D-2D matches: the fallback when the essential matrix is degenerate or unscaled.

Pure rotation, tiny baselines and planar views leave E without a usable translation; points with
known depth in the previous view (a depth map, or the tracker's own triangulated structure) pin
the motion down directly, scale included.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from giga.geometry import inverse, make_pose


@dataclass(frozen=True)
class PnPSettings:
    """The fallback motion from the reference's points of known depth (``tracker.pnp``)."""

    threshold_px: float = 1.0  # RANSAC reprojection threshold
    iterations: int = 100  # RANSAC iterations
    max_depth_m: float = 50.0  # prior depth up to this is used

def backproject(pts: np.ndarray, depth: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Points [N, 3] in the camera frame from pixels [N, 2] and their z-depths [N]."""
    rays = np.hstack([pts, np.ones((len(pts), 1))]) @ np.linalg.inv(K).T
    return rays * depth[:, None]


def solve_pnp(
    points_ref: np.ndarray,
    pts_cur: np.ndarray,
    K: np.ndarray,
    threshold_px: float = 1.0,
    iterations: int = 100,
    min_inliers: int = 10,
) -> tuple[np.ndarray, np.ndarray] | None:
    """(ref_T_cur [4, 4], inliers [N] bool) from ref-frame points [N, 3] seen at pixels [N, 2].

    RANSAC over P3P hypotheses, then Levenberg-Marquardt on the inliers. None when fewer than
    ``min_inliers`` agree.
    """
    if len(points_ref) < max(min_inliers, 4):
        return None
    obj = np.ascontiguousarray(points_ref, np.float64)
    img = np.ascontiguousarray(pts_cur, np.float64)
    try:  # degenerate samples (coincident or collinear points) make the solvers raise
        ok, rvec, tvec, idx = cv2.solvePnPRansac(
            obj, img, K, None, iterationsCount=iterations, reprojectionError=threshold_px, confidence=0.999,
            flags=cv2.SOLVEPNP_AP3P)
        if not ok or idx is None or len(idx) < min_inliers:
            return None
        idx = idx.ravel()
        rvec, tvec = cv2.solvePnPRefineLM(obj[idx], img[idx], K, None, rvec, tvec)
    except cv2.error:
        return None
    cur_T_ref = make_pose(cv2.Rodrigues(rvec)[0], tvec.ravel())
    if not np.all(np.isfinite(cur_T_ref)):
        return None
    inliers = np.zeros(len(obj), dtype=bool)
    inliers[idx] = True
    return inverse(cur_T_ref), inliers
