"""Keyframe selection of the DF-VO tracker: image motion since the last keyframe, or camera motion.

GigaSLAM makes a keyframe when the median optical flow from the last keyframe reaches 24 px: the
view has changed enough to add new map content, whatever the (monocular, unknown) scale of the
translation. ``MotionGate``'s translation / rotation / interval criteria can be added on top.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from giga.checkpoint import Stateful
from giga.tracker.keyframes import MotionGate

# On half-size images, 2 more pyramid levels of a 15 px window follow ~100 px of full-size motion;
# beyond that a keyframe is due anyway. Half size: a quarter of the pixels, and a 24 px threshold
# needs no sub-pixel precision.
LK_PARAMS = dict(winSize=(15, 15), maxLevel=2, criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.03))



@dataclass(frozen=True)
class KeyframeSettings:
    """When a frame becomes a keyframe (``tracker.keyframes``): any criterion that is on and met."""

    flow_px: float = 24.0  # the median LK flow from the last keyframe reaches this (0: off)
    min_translation: float = 0.0  # it moved this far (tracker units: m with depth; 0: off)
    min_rotation_deg: float = 0.0  # it turned this much (0: off)
    max_interval: int = 0  # every this many frames (0: off)

    def gate(self) -> FlowGate:
        motion = MotionGate(self.min_translation, self.min_rotation_deg, self.max_interval)
        uses_motion = self.min_translation > 0 or self.min_rotation_deg > 0 or self.max_interval > 0
        return FlowGate(self.flow_px, motion if uses_motion else None)


class FlowGate(Stateful):
    """Median Lucas-Kanade flow of the last keyframe's keypoints, plus an optional ``MotionGate``.

    Tracking ~150 textured points (not a dense grid) on half-size images keeps the gate at a few ms.
    """

    STATE = ("_small", "_points")

    def __init__(self, min_flow_px: float = 24.0, motion: MotionGate | None = None, max_points: int = 150):
        if min_flow_px < 0 or max_points < 1:
            raise ValueError("min_flow_px must be >= 0 and max_points >= 1")
        self.min_flow_px, self.motion, self.max_points = min_flow_px, motion, max_points
        self._small: np.ndarray | None = None  # keyframe image at half size
        self._points: np.ndarray | None = None  # [P, 1, 2] float32, half-size px

    def reset(self, gray: np.ndarray, points: np.ndarray, scores: np.ndarray | None = None) -> None:
        """Make ``gray`` the keyframe image, tracking its strongest ``points`` [N, 2] (px)."""
        if scores is not None and len(points) > self.max_points:
            points = points[np.argsort(-scores)[: self.max_points]]
        elif len(points) > self.max_points:
            points = points[np.linspace(0, len(points) - 1, self.max_points).astype(int)]
        self._small = cv2.pyrDown(gray)
        self._points = np.ascontiguousarray((points + 0.5) / 2 - 0.5, np.float32).reshape(-1, 1, 2)

    def flow_px(self, gray: np.ndarray) -> float:
        """Median flow (px) of the keyframe's points in ``gray``; inf when too few can be followed."""
        if self._small is None or self._points is None or len(self._points) == 0:
            return float("inf")
        moved, status, _ = cv2.calcOpticalFlowPyrLK(self._small, cv2.pyrDown(gray), self._points, None, **LK_PARAMS)
        ok = status.ravel() == 1
        if ok.sum() < max(5, 0.1 * len(ok)):  # lost sight of the keyframe: it is time for a new one
            return float("inf")
        flow = np.linalg.norm((moved - self._points).reshape(-1, 2)[ok], axis=1)
        return float(2.0 * np.median(flow))

    def is_keyframe(self, flow_px: float, pose: np.ndarray, keyframe_pose: np.ndarray | None,
                    frames_since: int) -> bool:
        by_flow = flow_px >= self.min_flow_px > 0
        by_motion = self.motion is not None and self.motion.is_keyframe(pose, keyframe_pose, frames_since)
        return bool(by_flow or by_motion)
