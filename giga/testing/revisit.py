"""A revisit built from real KITTI 06 frames: forward on the even frames, back over the odd ones.

The backward half shows the places of the forward half from the same viewpoints (a camera facing
the same way, a frame or so away). The keyframes carry no depth (KITTI 06 here has no depth maps);
their landmarks are triangulated from each frame and the frame two on with the ground-truth poses,
as a tracker with a correct metric scale would give them. Such landmarks are sparse (forward motion
leaves little parallax), so the loop detector is run on it with 1500 ORB features (``ORB``).
Shared by ``tests/loop/test_kitti_revisit.py`` and ``experiments/bench/bench_loop_detection.py``.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from giga.data.kitti import KittiOdometry
from giga.geometry import inverse
from giga.loop.features import OrbSettings, extract_orb
from giga.types import Frame, Keyframe, TrackResult

ORB = OrbSettings(n_features=1500)
MIN_PARALLAX_DEG = 0.5  # points seen under a smaller angle have mostly noise for depth
BASELINE_FRAMES = 2  # landmarks from each frame and the frame two on (about 2.4 m)


def gt_landmarks(a: Frame, b: Frame, orb: OrbSettings = OrbSettings()) -> np.ndarray:
    """[N, 3] points in ``a``'s camera: ``a``'s ORB keypoints tracked into ``b`` (LK) and triangulated with the
    GT poses, as a tracker working on ORB features with a correct scale would give them."""
    ga, gb = (cv2.cvtColor(f.image, cv2.COLOR_RGB2GRAY) for f in (a, b))
    pa = extract_orb(a.image, orb).keypoints.reshape(-1, 1, 2)
    pb, ok, _ = cv2.calcOpticalFlowPyrLK(ga, gb, pa, None, winSize=(21, 21), maxLevel=4)
    back, ok_back, _ = cv2.calcOpticalFlowPyrLK(gb, ga, pb, None, winSize=(21, 21), maxLevel=4)
    keep = (ok[:, 0] == 1) & (ok_back[:, 0] == 1) & (np.linalg.norm(back - pa, axis=2)[:, 0] < 0.5)
    pa, pb = pa[keep, 0].astype(np.float64), pb[keep, 0].astype(np.float64)
    K = a.intrinsics.K
    b_T_a = inverse(b.gt_pose) @ a.gt_pose
    X = cv2.triangulatePoints(K @ np.eye(4)[:3], K @ b_T_a[:3], pa.T, pb.T)
    X = (X[:3] / X[3]).T
    reproj = (K @ (X @ b_T_a[:3, :3].T + b_T_a[:3, 3]).T).T
    err = np.linalg.norm(reproj[:, :2] / reproj[:, 2:] - pb, axis=1)
    ray_b = X - inverse(b_T_a)[:3, 3]  # from b's centre, in a's frame
    cos = np.einsum("ij,ij->i", X, ray_b) / (np.linalg.norm(X, axis=1) * np.linalg.norm(ray_b, axis=1))
    parallax = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    return X[(X[:, 2] > 1) & (X[:, 2] < 60) & (err < 1.0) & (parallax >= MIN_PARALLAX_DEG)]


def there_and_back(kitti_root: str | Path) -> list[Keyframe]:
    """KITTI 06 frames 0-50 as keyframes: forward on the even frames, back over the odd ones."""
    ds = KittiOdometry(kitti_root, sequence=6)
    frames = [ds.frame(i) for i in range(len(ds))]
    keyframes = []
    for i in list(range(0, 51, 2)) + list(range(49, 0, -2)):
        other = i + BASELINE_FRAMES if i + BASELINE_FRAMES <= 50 else i - BASELINE_FRAMES
        track = TrackResult(frames[i].gt_pose, is_keyframe=True, landmarks=gt_landmarks(frames[i], frames[other], ORB))
        keyframes.append(Keyframe(len(keyframes), frames[i], frames[i].gt_pose, None, track))
    return keyframes
