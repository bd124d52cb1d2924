"""The orchestrator's bookkeeping: keyframes, pose updates, revisions, failures mid-sequence."""

from dataclasses import replace

import numpy as np
import pytest

from giga.callbacks.base import Callback
from giga.callbacks.journal import JournalCallback
from giga.eval.journal import read_journal
from giga.geometry import is_valid_pose, make_pose
from giga.interfaces import Backend, Tracker
from giga.pipeline import Components, Pipeline
from giga.tracker.ground_truth import GroundTruthTracker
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


class CorruptingTracker(GroundTruthTracker):
    """The ground truth, except that frames ``at`` get ``bad`` as their pose (the input under test)."""

    def __init__(self, at, bad):
        super().__init__(min_translation_m=1.0, max_interval=0)
        self.at, self.bad = set(at), bad

    def track(self, frame, depth, context):
        result = super().track(frame, depth, context)
        if frame.index in self.at:
            return TrackResult(self.bad.copy(), is_keyframe=True, diagnostics={"model": "essential"})
        return result


def skewed_pose():
    """A 'pose' whose rotation block is sheared: what a diverging tracker hands back."""
    pose = make_pose(np.eye(3), [0.0, 0.0, 1.0])
    pose[0, 1] = 0.4
    return pose


@pytest.mark.parametrize("bad, reason", [(np.full((4, 4), np.nan), "non-finite pose from tracker"),
                                         (skewed_pose(), "invalid pose from tracker: the rotation is not orthonormal")])
def test_unusable_pose_is_predicted_and_the_run_goes_on(bad, reason, caplog):
    frames = straight_drive(10)
    with caplog.at_level("WARNING", logger="giga.pipeline"):
        result = Pipeline(Components(tracker=CorruptingTracker(at={4, 5}, bad=bad))).run(frames)
    assert result.completed and len(result.frames) == 10
    poses = result.poses()
    assert all(is_valid_pose(T) for T in poses)
    # constant velocity from the last motion (0.5 m per frame): the prediction is the ground truth here
    np.testing.assert_allclose(poses, np.stack([f.gt_pose for f in frames]), atol=1e-9)
    for r in result.frames:
        predicted = r.index in (4, 5)
        assert r.tracking_lost == predicted and r.diagnostics.get("predicted", False) == predicted
        if predicted:
            assert r.diagnostics["reason"].startswith(reason) and not r.is_keyframe
    assert sum("predicting its pose" in m for m in caplog.messages) == 2  # one warning per frame


def test_unusable_first_poses_are_identity_then_the_previous_pose():
    frames = straight_drive(4)
    result = Pipeline(Components(tracker=CorruptingTracker(at={0, 1}, bad=np.full((4, 4), np.inf)))).run(frames)
    assert result.completed and result.frames[0].is_keyframe  # the first frame still founds the map
    np.testing.assert_allclose(result.poses()[:2], np.stack([np.eye(4), np.eye(4)]))
    assert [r.tracking_lost for r in result.frames] == [True, True, False, False]


class SkewingTracker(GroundTruthTracker):
    """Composes the true motion onto the pipeline's previous pose with a slight shear (1e-5, as
    rounding and refinement leave): well within tolerance, the input under test."""

    def __init__(self):
        super().__init__(min_translation_m=1.0, max_interval=0)
        self.previous_gt = None

    def track(self, frame, depth, context):
        result = super().track(frame, depth, context)
        if self.previous_gt is not None:
            motion = np.linalg.inv(self.previous_gt) @ frame.gt_pose
            motion[0, 1] += 1e-5
            result = TrackResult(context.previous_pose @ motion, result.is_keyframe)
        self.previous_gt = frame.gt_pose
        return result


def test_slightly_skewed_poses_are_stored_rigid_and_do_not_compound():
    """Stored as they come, the skew would triple at every keyframe (through ref_T_cam and the next
    previous_pose) and pass the 1e-3 tolerance within a few keyframes; stored rigid, it never adds up."""
    frames = straight_drive(40)  # a keyframe every 2 frames: 20 keyframes
    result = Pipeline(Components(tracker=SkewingTracker())).run(frames)
    assert result.completed and not any(r.tracking_lost for r in result.frames)
    assert max(np.abs(T[:3, :3].T @ T[:3, :3] - np.eye(3)).max() for T in result.poses()) < 1e-12
    np.testing.assert_allclose(result.poses(), np.stack([f.gt_pose for f in frames]), atol=1e-3)


class OneShotBackend(Backend):
    """A backend that answers once, when three keyframes exist, with ``update(poses)``."""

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
        return self.update(self.poses)

    def update(self, poses) -> PoseUpdates:
        raise NotImplementedError


class NaNBackend(OneShotBackend):
    """A backend whose one solution holds a non-finite pose."""

    def update(self, poses):
        new = np.stack(poses[:3]).copy()
        new[0, 0, 3] += 1.0
        new[2] = np.nan
        return PoseUpdates((0, 1, 2), np.stack(poses[:3]), new)


def test_non_finite_backend_update_is_dropped(caplog):
    frames = straight_drive(12)
    tracker = GroundTruthTracker(min_translation_m=0, min_rotation_deg=0, max_interval=4)
    with caplog.at_level("WARNING", logger="giga.pipeline"):
        result = Pipeline(Components(tracker=tracker, backend=NaNBackend())).run(frames)
    assert result.completed and "update of 3 keyframes dropped" in caplog.text
    np.testing.assert_allclose(result.poses(), np.stack([f.gt_pose for f in frames]))  # nothing applied


class ShiftSecondKeyframe(OneShotBackend):
    """Moves keyframe 1 by +1 m in x once three keyframes exist."""

    def update(self, poses):
        new = poses[1].copy()
        new[0, 3] += 1.0
        return PoseUpdates((1,), poses[1][None], new[None])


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


def test_stage_times_account_for_the_run():
    frames = straight_drive(12)
    tracker = GroundTruthTracker(min_translation_m=0, min_rotation_deg=0, max_interval=4)
    result = Pipeline(Components(tracker=tracker, backend=ShiftSecondKeyframe())).run(frames)
    assert set(result.stage_s) == {"reading", "depth", "tracking", "backend"}
    assert all(s >= 0 for s in result.stage_s.values()) and sum(result.stage_s.values()) <= result.wall_s


class RevisingTracker(GroundTruthTracker):
    """The ground truth 1 m off sideways before frame ``at``; at ``at`` it revises the frames before
    to the ground truth (``bad``: to a broken pose), as the dfvo smoother revises frames after the fact."""

    def __init__(self, at: int, bad: bool = False):
        super().__init__(min_translation_m=0, min_rotation_deg=0, max_interval=4)
        self.at, self.bad, self.truth = at, bad, {}

    def track(self, frame, depth, context):
        result = super().track(frame, depth, context)
        self.truth[frame.index] = frame.gt_pose
        if frame.index < self.at:
            return replace(result, pose=make_pose(np.eye(3), [1.0, 0.0, 0.0]) @ frame.gt_pose)
        if frame.index == self.at:
            revised = {i: (np.full((4, 4), np.nan) if self.bad else T) for i, T in self.truth.items() if i < self.at}
            return replace(result, revised=revised)
        return result


class Revisions(Callback):
    def __init__(self):
        self.frames, self.keyframes = [], []

    def on_frames_revised(self, result, records):
        self.frames += [r.index for r in records]

    def on_pose_updates(self, result, updates):
        self.keyframes += list(updates.keyframe_ids)


def test_tracker_revisions_move_earlier_frames_and_keyframes(tmp_path):
    frames = straight_drive(12)
    seen = Revisions()
    pipeline = Pipeline(Components(tracker=RevisingTracker(at=6)), callbacks=[seen, JournalCallback(tmp_path)])
    result = pipeline.run(frames)
    np.testing.assert_allclose(result.poses(), np.stack([f.gt_pose for f in frames]), atol=1e-12)
    assert seen.frames == [0, 1, 2, 3, 4, 5] and seen.keyframes == [0, 1]  # keyframes at frames 0 and 4
    np.testing.assert_allclose(read_journal(tmp_path).poses, result.poses(), atol=1e-12)  # the journal follows


class Silent(Backend):
    """A backend that never changes a pose: it owns the keyframes' poses all the same."""

    def add_keyframe(self, keyframe):
        pass

    def add_loop(self, candidate):
        pass

    def optimize(self):
        return None


def test_with_a_backend_tracker_revisions_leave_the_keyframes_to_it():
    frames = straight_drive(12)
    seen = Revisions()
    result = Pipeline(Components(tracker=RevisingTracker(at=6), backend=Silent()), callbacks=[seen]).run(frames)
    x = result.poses()[:, 0, 3]
    np.testing.assert_allclose(x[[0, 4]], 1.0)  # the keyframes stay where the backend has them
    np.testing.assert_allclose(x[[1, 2, 3, 5, 6, 7, 8, 9, 10, 11]], 0.0, atol=1e-12)
    assert seen.frames == [1, 2, 3, 5] and seen.keyframes == []


def test_a_broken_revision_is_dropped(caplog):
    frames = straight_drive(12)
    with caplog.at_level("WARNING", logger="giga.pipeline"):
        result = Pipeline(Components(tracker=RevisingTracker(at=6, bad=True))).run(frames)
    assert result.completed and "revision dropped" in caplog.text
    np.testing.assert_allclose(result.poses()[:6, 0, 3], 1.0)
