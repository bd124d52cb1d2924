"""Loop detector ``gt_proximity``: loops from ground-truth poses, an oracle for ablations.

A keyframe closes a loop with the nearest keyframe at least ``min_gap`` keyframes older whose
ground-truth position lies within ``max_distance_m`` and whose viewing direction differs by at most
``max_angle_deg``; ``match_T_query`` is the ground-truth relative pose (metric, scale 1).
Loops are thinned by the same non-maximum suppression as ``dbow``.
"""

from __future__ import annotations

import numpy as np

from giga.checkpoint import Stateful
from giga.errors import ConfigError, DatasetError
from giga.geometry import inverse, rotation_angle_deg
from giga.interfaces import LoopDetector
from giga.loop.nms import suppressed
from giga.types import Keyframe, LoopCandidate


class GroundTruthProximity(LoopDetector, Stateful):
    requires = frozenset({"gt_poses"})
    STATE = ("_poses", "_accepted")

    def __init__(
        self,
        max_distance_m: float = 3.0,  # keyframes whose true positions are this close revisit a place ...
        max_angle_deg: float = 20.0,  # ... when they also look the same way, within this angle
        min_gap: int = 50,  # and the match is at least this many keyframes older (as loop=dbow)
        nms_radius: int = 25,  # one loop per place pair: none within this many keyframes of an accepted one (as dbow)
    ):
        if not max_distance_m > 0 or not max_angle_deg > 0 or min_gap < 1 or nms_radius < 0:
            raise ConfigError("loop: gt_proximity needs max_distance_m > 0, max_angle_deg > 0, min_gap >= 1 and "
                              f"nms_radius >= 0, got {max_distance_m}, {max_angle_deg}, {min_gap}, {nms_radius}")
        self.max_distance_m, self.max_angle_deg = max_distance_m, max_angle_deg
        self.min_gap, self.nms_radius = min_gap, nms_radius
        self._poses: list[np.ndarray] = []
        self._accepted: list[LoopCandidate] = []

    def add_keyframe(self, keyframe: Keyframe) -> list[LoopCandidate]:
        pose = keyframe.frame.gt_pose
        if pose is None:
            raise DatasetError(f"loop=gt_proximity needs ground-truth poses, but frame {keyframe.frame.index} "
                               f"({keyframe.frame.source}) has none")
        q = len(self._poses)
        self._poses.append(np.asarray(pose, np.float64))
        older = np.stack(self._poses[: max(0, q - self.min_gap + 1)]) if q >= self.min_gap else np.zeros((0, 4, 4))
        if not len(older):
            return []
        distance = np.linalg.norm(older[:, :3, 3] - pose[:3, 3], axis=1)
        for m in np.argsort(distance, kind="stable"):
            if distance[m] > self.max_distance_m:
                break
            rel = inverse(older[m]) @ pose
            if rotation_angle_deg(rel[:3, :3]) > self.max_angle_deg or suppressed(self._accepted, q, int(m),
                                                                                     self.nms_radius):
                continue
            loop = LoopCandidate(keyframe.id, int(m), score=1.0, match_T_query=rel)
            self._accepted.append(loop)
            return [loop]
        return []
