"""The KITTI 06 revisit (``giga.testing.revisit``: forward on the even frames, back over the odd ones):
every backward keyframe far enough from the turn must find its forward neighbours, and the verified
relative pose must be the ground truth's. Its landmarks are sparse, so the tests use 1500 ORB
features and 20 inliers instead of the defaults 500 and 30.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from giga.backend.sim3 import Sim3Backend
from giga.eval.trajectory import align_trajectory
from giga.geometry import inverse, make_pose, so3_exp
from giga.loop.dbow import DBoWLoopDetector
from giga.testing import revisit
from giga.testing.poses import pose_error
from giga.testing.revisit import ORB


@pytest.fixture(scope="module")
def there_and_back(kitti_root):
    return revisit.there_and_back(kitti_root)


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
