"""Tracker ``gt``: the dataset's ground-truth poses, for mapping-only experiments and oracles."""

from __future__ import annotations

from giga.checkpoint import Stateful
from giga.errors import DatasetError
from giga.interfaces import Tracker
from giga.tracker.keyframes import MotionGate
from giga.types import DepthPrediction, Frame, TrackingContext, TrackResult


class GroundTruthTracker(Tracker, Stateful):
    """Returns each frame's ground-truth pose; keyframes by a motion gate."""

    requires = frozenset({"gt_poses"})
    STATE = ()  # each pose is the dataset's: nothing to carry between frames

    def __init__(
        self,
        min_translation_m: float = 2.5,  # a keyframe once the camera moved this far (m) since the last one (0: off)
        min_rotation_deg: float = 10.0,  # a keyframe once it turned this much (degrees) since the last one (0: off)
        max_interval: int = 10,  # a keyframe once this many frames have passed since the last one (0: off)
    ):
        self.gate = MotionGate(min_translation_m, min_rotation_deg, max_interval)

    def track(self, frame: Frame, depth: DepthPrediction | None, context: TrackingContext) -> TrackResult:
        if frame.gt_pose is None:
            raise DatasetError(
                f"tracker=gt needs ground-truth poses, but frame {frame.index} ({frame.source}) has none"
            )
        pose = frame.gt_pose.copy()
        since = frame.index - context.keyframe_index if context.keyframe_index is not None else 0
        return TrackResult(pose=pose, is_keyframe=self.gate.is_keyframe(pose, context.keyframe_pose, since))
