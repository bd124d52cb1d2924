"""A keyframe gate on camera motion: the part of keyframe selection every tracker can share."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from giga.geometry import relative, rotation_angle_deg


@dataclass(frozen=True)
class MotionGate:
    """A frame becomes a keyframe when it moved or turned enough since the last keyframe.

    ``max_interval`` frames without a keyframe also make one, so slow motion still maps.
    A value of 0 disables that criterion.
    """

    min_translation_m: float = 1.0
    min_rotation_deg: float = 5.0
    max_interval: int = 10

    def __post_init__(self) -> None:
        if self.min_translation_m < 0 or self.min_rotation_deg < 0 or self.max_interval < 0:
            raise ValueError("keyframe gate thresholds must be >= 0")

    def is_keyframe(self, pose: np.ndarray, keyframe_pose: np.ndarray | None, frames_since: int) -> bool:
        if keyframe_pose is None:
            return True
        motion = relative(keyframe_pose, pose)
        moved = np.linalg.norm(motion[:3, 3]) >= self.min_translation_m > 0
        turned = rotation_angle_deg(motion[:3, :3]) >= self.min_rotation_deg > 0
        waited = 0 < self.max_interval <= frames_since
        return bool(moved or turned or waited)
