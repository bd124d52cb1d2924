"""The orchestrator's bookkeeping: keyframes, pose updates, failures mid-sequence."""

import numpy as np
import pytest

from giga.geometry import make_pose
from giga.interfaces import Backend, Tracker
from giga.pipeline import Components, Pipeline
from giga.tracking.ground_truth import GroundTruthTracker
from giga.types import Frame, Intrinsics, PoseUpdates, TrackResult

K = Intrinsics(50.0, 50.0, 16.0, 12.0, 32, 24)


def straight_drive(n=30, step=0.5):
    image = np.zeros((24, 32, 3), np.uint8)
    return [Frame(i, 0.1 * i, image, K, gt_pose=make_pose(np.eye(3), [0, 0, step * i])) for i in range(n)]


def test_gt_tracker_poses_and_keyframes():
    frames = straight_drive()
    result = Pipeline(Components(tracker=GroundTruthTracker(min_translation_m=2.0, max_interval=0))).run(frames)
    assert result.completed and len(result.frames) == 30
    assert np.allclose(result.poses(), np.stack([f.gt_pose for f in frames]))
    kf_frames = [r.index for r in result.frames if r.is_keyframe]
    assert kf_frames == [0, 4, 8, 12, 16, 20, 24, 28]  # every 2 m at 0.5 m per frame


class ExplodingTracker(Tracker):
    def __init__(self, at):
        self.at = at

    def track(self, frame, depth, context):
        if frame.index == self.at:
            raise RuntimeError("boom")
        return TrackResult(frame.gt_pose, is_keyframe=frame.index % 3 == 0)


def test_failure_mid_sequence_keeps_what_was_computed():
    result = Pipeline(Components(tracker=ExplodingTracker(at=10))).run(straight_drive())
    assert not result.completed and "boom" in result.error
    assert len(result.frames) == 10 and result.poses().shape == (10, 4, 4)


class NaNTracker(Tracker):
    def track(self, frame, depth, context):
        pose = np.full((4, 4), np.nan) if frame.index == 4 else frame.gt_pose
        return TrackResult(pose, is_keyframe=True)


def test_non_finite_pose_is_refused_not_stored():
    result = Pipeline(Components(tracker=NaNTracker())).run(straight_drive(8))
    assert "non-finite" in result.error and len(result.frames) == 4
    assert np.all(np.isfinite(result.poses()))


class ShiftSecondKeyframe(Backend):
    """Moves keyframe 1 by +1 m in x once three keyframes exist."""

    def __init__(self):
        self.poses, self.done = [], False

    def add_keyframe(self, keyframe):
        self.poses.append(keyframe.pose)

    def add_loop(self, candidate):
        pass

    def optimize(self):
        if len(self.poses) < 3 or self.done:
            return None
        self.done = True
        new = self.poses[1].copy()
        new[0, 3] += 1.0
        return PoseUpdates((1,), self.poses[1][None], new[None])


def test_frames_follow_their_keyframe_after_an_update():
    frames = straight_drive(12)
    tracker = GroundTruthTracker(min_translation_m=0, min_rotation_deg=0, max_interval=4)
    result = Pipeline(Components(tracker=tracker, backend=ShiftSecondKeyframe())).run(frames)
    poses = result.poses()
    ref = np.array([r.keyframe_id for r in result.frames])
    assert list(ref) == [0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2]
    shift = poses[:, 0, 3]
    assert np.allclose(shift[ref == 1], 1.0) and np.allclose(shift[ref != 1], 0.0)


def test_bad_window_config_raises():
    with pytest.raises(ValueError, match="window_recent"):
        Pipeline(Components(tracker=GroundTruthTracker()), window_recent=0)
