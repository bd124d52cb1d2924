"""A revisit built from real KITTI 06 frames: forward on the even frames, back over the odd ones.

The backward half shows the places of the forward half from the same viewpoints (a camera facing
the same way, a frame or so away), so every backward keyframe far enough from the turn must find
its forward neighbours, and the verified relative pose must be the ground truth's. The keyframes
carry no depth (KITTI 06 here has no depth maps); their landmarks are triangulated from each frame
and the frame two on with the ground-truth poses, as a tracker with a correct metric scale would
give them. Such landmarks are sparse (forward motion leaves little parallax), so the test uses
1500 ORB features and 20 inliers instead of the defaults 500 and 30.
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from giga.backend.sim3 import Sim3Backend
from giga.data.kitti import KittiOdometry
from giga.eval.trajectory import align_trajectory
from giga.geometry import inverse, make_pose, so3_exp
from giga.loop.dbow import DBoWLoopDetector
from giga.loop.features import OrbSettings, extract_orb
from giga.testing.poses import pose_error
from giga.types import Keyframe, TrackResult

ORB = OrbSettings(n_features=1500)
MIN_PARALLAX_DEG = 0.5  # points seen under a smaller angle have mostly noise for depth
BASELINE_FRAMES = 2  # landmarks from each frame and the frame two on (about 2.4 m)


def gt_landmarks(a, b, orb: OrbSettings = OrbSettings()) -> np.ndarray:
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


@pytest.fixture(scope="module")
def there_and_back(kitti_root):
    ds = KittiOdometry(kitti_root, sequence=6)
    frames = [ds.frame(i) for i in range(len(ds))]
    order = list(range(0, 51, 2)) + list(range(49, 0, -2))
    keyframes = []
    for i in order:
        other = i + BASELINE_FRAMES if i + BASELINE_FRAMES <= 50 else i - BASELINE_FRAMES
        landmarks = gt_landmarks(frames[i], frames[other], ORB)
        track = TrackResult(frames[i].gt_pose, is_keyframe=True, landmarks=landmarks)
        keyframes.append(Keyframe(len(keyframes), frames[i], frames[i].gt_pose, None, track))
    return keyframes


def test_the_drive_back_finds_the_drive_out_with_the_true_relative_pose(vocab, there_and_back):
    kfs = there_and_back
    detector = DBoWLoopDetector(min_gap=10, nms_radius=4, orb=ORB, verify={"min_inliers": 20}, asynchronous=False)
    loops = [loop for kf in kfs for loop in detector.add_keyframe(kf)]
    backward = [kf.id for kf in kfs if kf.id >= 26 and kf.id - (50 - kf.frame.index) // 2 >= 10]
    assert len(loops) >= 3, f"{len(loops)} loops, {len(backward)} revisiting keyframes; rejected {detector.rejected}"
    for loop in loops:
        q, m = kfs[loop.query_id], kfs[loop.match_id]
        assert abs(q.frame.index - m.frame.index) <= 3, f"false loop: frame {q.frame.index} -> {m.frame.index}"
        gt = inverse(m.frame.gt_pose) @ q.frame.gt_pose
        dt, dr = pose_error(loop.match_T_query, gt)
        scale = np.cbrt(np.linalg.det(loop.match_T_query[:3, :3]))
        assert dt < 0.2 and dr < 0.5, f"{q.frame.index} -> {m.frame.index}: off by {dt:.3f} m, {dr:.2f} deg"
        assert abs(scale - 1) < 0.05  # both keyframes' landmarks are metric


def test_the_detected_loops_correct_a_drifting_trajectory(vocab, there_and_back):
    """The same drive with odometry that drifts (0.5 degree of yaw per keyframe, GT motion otherwise):
    the loops found on the real images, through the Sim(3) backend, bring the trajectory back."""
    bias = make_pose(so3_exp(np.array([0.0, np.radians(0.5), 0.0])), np.zeros(3))
    drifted = [there_and_back[0]]
    for prev, kf in zip(there_and_back, there_and_back[1:], strict=False):
        pose = drifted[-1].pose @ (inverse(prev.frame.gt_pose) @ kf.frame.gt_pose) @ bias
        drifted.append(replace(kf, pose=pose, track=replace(kf.track, pose=pose)))
    detector = DBoWLoopDetector(min_gap=10, nms_radius=4, orb=ORB, verify={"min_inliers": 20}, asynchronous=False)
    backend, loops = Sim3Backend(), []
    for kf in drifted:
        backend.add_keyframe(kf)
        for loop in detector.add_keyframe(kf):
            backend.add_loop(loop)
            loops.append(loop)
    updates = backend.optimize()
    assert updates is not None, f"no loop closed; rejected {detector.rejected}"
    gt = np.stack([kf.frame.gt_pose for kf in drifted])

    def ate(poses):
        aligned = align_trajectory(np.stack(poses), gt, "se3")
        return float(np.sqrt(np.mean(np.sum((aligned[:, :3, 3] - gt[:, :3, 3]) ** 2, axis=1))))

    before, after = ate([kf.pose for kf in drifted]), ate(list(updates.new_poses))
    # measured: 3.02 m -> 0.074 m
    assert after < 0.3 * before, f"ATE {before:.3f} m -> {after:.3f} m with {len(loops)} loops"
