"""Sub-pixel refinement of descriptor matches by Lucas-Kanade: DF-VO's flow precision for sparse features.

DISK reports keypoints on the pixel grid and ORB's FAST corners are about as coarse (~0.4 px
match noise on KITTI, against ~0.1 px for SIFT's interpolated extrema). Two-view depths inherit
that noise, and the monocular scale, handed from pair to pair through triangulated points, turns
it into drift. Matching decides which points correspond; LK then places the current point where
the reference patch really went. The refined position replaces the keypoint, so the next pair
refines from it again and a track stays on the same surface point.
"""

from __future__ import annotations

import cv2
import numpy as np

#: A small window at full resolution and no pyramid: the match is already within a pixel or two.
LK_REFINE = dict(winSize=(7, 7), maxLevel=0, flags=cv2.OPTFLOW_USE_INITIAL_FLOW,
                 criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.01))


def refine_matches(gray_ref: np.ndarray, gray_cur: np.ndarray, pts_ref: np.ndarray, pts_cur: np.ndarray,
                   max_shift_px: float = 3.0) -> np.ndarray:
    """[M, 2] current positions of the reference points [M, 2], starting from the matched ones [M, 2].

    A match keeps its matched position where LK fails or would move it more than ``max_shift_px``.
    """
    if len(pts_ref) == 0:
        return pts_cur.copy()
    src = np.ascontiguousarray(pts_ref, np.float32).reshape(-1, 1, 2)
    guess = np.ascontiguousarray(pts_cur, np.float32).reshape(-1, 1, 2)
    out, status, _ = cv2.calcOpticalFlowPyrLK(gray_ref, gray_cur, src, guess.copy(), **LK_REFINE)
    out = out.reshape(-1, 2).astype(np.float64)
    ok = (status.ravel() == 1) & (np.linalg.norm(out - pts_cur, axis=1) <= max_shift_px) & np.isfinite(out).all(1)
    return np.where(ok[:, None], out, pts_cur)
