"""Helpers of the loop tests: the true revisits of a keyframe list and a
tracker whose odometry drifts (ground-truth motion between frames with a constant yaw bias: not a
stand-in for a real tracker's behaviour but a controlled one, the heading error growing linearly
with distance, which is what loop closure is there to undo)."""

from __future__ import annotations

import numpy as np

from giga.geometry import inverse, make_pose, rotation_angle_deg, so3_exp
from giga.interfaces import Tracker
from giga.tracker.keyframes import MotionGate
from giga.types import TrackResult


class DriftingTracker(Tracker):
    requires = frozenset({"gt_poses"})

    def __init__(self, yaw_deg_per_frame: float = 0.05, scale_per_frame: float = 1.0):
        self.bias = make_pose(so3_exp(np.array([0.0, np.radians(yaw_deg_per_frame), 0.0])), np.zeros(3))
        self.scale = scale_per_frame
        self.gate = MotionGate(2.5, 10.0, 10)
        self._previous_gt = None

    def track(self, frame, depth, context):
        if self._previous_gt is None or context.previous_pose is None:
            pose = frame.gt_pose.copy()
        else:
            motion = inverse(self._previous_gt) @ frame.gt_pose
            motion[:3, 3] *= self.scale
            pose = context.previous_pose @ motion @ self.bias
            u, _, vt = np.linalg.svd(pose[:3, :3])  # chained products lose orthogonality: project back
            pose[:3, :3] = u @ vt
        self._previous_gt = frame.gt_pose
        since = frame.index - context.keyframe_index if context.keyframe_index is not None else 0
        return TrackResult(pose, is_keyframe=self.gate.is_keyframe(pose, context.keyframe_pose, since))


def true_revisits(keyframes, min_gap: int, radius_m: float = 3.0, max_angle_deg: float = 20.0) -> set[int]:
    """Query keyframe ids whose true position is within ``radius_m`` of a keyframe ``min_gap`` older, looking alike."""
    out = set()
    for q in keyframes:
        for m in keyframes[: max(0, q.id - min_gap + 1)]:
            rel = inverse(m.frame.gt_pose) @ q.frame.gt_pose
            if np.linalg.norm(rel[:3, 3]) <= radius_m and rotation_angle_deg(rel[:3, :3]) <= max_angle_deg:
                out.add(q.id)
                break
    return out

