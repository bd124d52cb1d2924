"""Tracker ``orbslam3``: ORB-SLAM3 monocular (its tracking, local mapping and loop closing threads).

ORB-SLAM3 keeps its own map and world frame. giga owns the poses (they move after giga's loop
corrections), so each frame's pose is giga's previous pose composed with ORB-SLAM3's motion since
the previous frame, as giga's own trackers do. Frames before ORB-SLAM3 has initialised its map,
and frames it reports lost, are flagged lost (the pipeline predicts them and re-places them once
tracking returns). When ORB-SLAM3 corrects its own map (a loop closure or a global bundle
adjustment), the step across the correction is not a motion: that frame is predicted at constant
velocity. Keyframes for giga's map come from giga's flow gate, as with ``tracker=dfvo``. ORB-SLAM3
runs in a process of its own per sequence (``worker``); if that process dies, a new one starts a
new map and the frames until it has initialised are lost, as after any loss.

ORB-SLAM3's mapping threads expect frames at the camera's rate: ``pace`` waits out that fraction
of each frame interval (fed as fast as it tracks on 2 cores, local mapping falls behind and
tracking is lost within 30 KITTI frames; docs/benchmarks.md in giga).
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from giga.errors import ComponentUnavailable
from giga.geometry import inverse, is_finite_pose, project_to_se3, se3_exp, se3_log, transform_points
from giga.interfaces import Tracker
from giga.settings import settings
from giga.tracker.dfvo.flow_gate import KeyframeSettings
from giga.types import DepthPrediction, Frame, TrackingContext, TrackResult
from giga_orbslam3.settings_file import OrbExtractor, write_settings
from giga_orbslam3.vocabulary import vocabulary_file
from giga_orbslam3.worker import SlamProcess, Tracked


def _bindings():
    try:
        import pyorbslam3
    except ImportError as exc:  # the wheel also needs the OpenGL and X11 runtime libraries
        raise ComponentUnavailable(f"tracker=orbslam3 needs pyorbslam3 ({exc}): pip install pyorbslam3; on a minimal "
                                   "Debian/Ubuntu also apt install libgl1 libegl1 libopengl0 libsm6 libice6 libxext6",
                                   fallback="dfvo") from None
    return pyorbslam3


#: ORB-SLAM3 processes that may die in one sequence before the run stops with the error.
MAX_RESTARTS = 3


class ORBSLAM3Tracker(Tracker):
    """ORB-SLAM3 monocular through ``pyorbslam3``; ``vocabulary`` None trains giga's own 6-level tree."""

    def __init__(
        self,
        # ORB-SLAM's ORBvoc.txt, a DBoW2 .txt or a giga .npz (giga-vocab -L 6); null: giga's own 6-level tree
        vocabulary: str | None = None,
        fps: float = 10.0,  # the camera's frame rate, as ORB-SLAM3's settings give it (keyframe spacing)
        pace: float = 1.0,  # each frame takes at least this fraction of the frame interval (1: real time; 0: no wait)
        orb: OrbExtractor = OrbExtractor(),  # ORB-SLAM3's extractor (its KITTI settings)
        keyframes: KeyframeSettings = KeyframeSettings(),  # giga's keyframes (for its map), as tracker=dfvo makes them
        # a file for ORB-SLAM3's own console messages (null: discarded, not mixed into giga's output)
        console_log: str | None = None,
    ):
        if fps <= 0 or pace < 0:
            raise ValueError("tracker.fps must be > 0 and tracker.pace >= 0")
        _bindings()
        self.vocabulary = vocabulary_file(vocabulary)  # checked (and trained) before frame 0
        self.fps, self.pace = fps, pace
        self.console_log = None if console_log is None else str(Path(console_log).expanduser())
        self.orb = settings(OrbExtractor, orb, "tracker.orb")
        self.gate = settings(KeyframeSettings, keyframes, "tracker.keyframes").gate()
        self._folder = Path(tempfile.mkdtemp(prefix="giga_orbslam3_"))
        self._slam = None
        self._size: tuple[int, int] | None = None

    def describe(self) -> str:
        return f"{super().describe()}(vocabulary {self.vocabulary.name})"

    def track(self, frame: Frame, depth: DepthPrediction | None, context: TrackingContext) -> TrackResult:
        start = time.perf_counter()
        if context.previous_pose is None or self._slam is None or self._size != (frame.width, frame.height):
            self._start(frame)
        previous = np.eye(4) if context.previous_pose is None else np.asarray(context.previous_pose, np.float64)
        gray = cv2.cvtColor(frame.image, cv2.COLOR_RGB2GRAY) if frame.image.ndim == 3 else frame.image
        tracked = self._track(gray, frame.timestamp)
        corrected = tracked.map_changed
        diag = {"model": tracked.state, "n_inliers": tracked.n_points, "orbslam3_map_changed": corrected}
        world_T_cam = tracked.world_T_cam
        lost = world_T_cam is None or not is_finite_pose(world_T_cam)
        if lost:
            step = self._velocity
        elif self._last is None or corrected:  # (re)initialised, or ORB-SLAM3's world moved under us
            step = self._velocity if corrected else np.eye(4)
        else:
            step = project_to_se3(inverse(self._last) @ world_T_cam)
        pose = project_to_se3(previous @ step)
        if not lost:
            self._velocity = se3_exp(se3_log(step))
        self._last = None if lost else world_T_cam
        landmarks = None
        if not lost:
            landmarks = transform_points(inverse(world_T_cam), tracked.points).astype(np.float32)
        is_keyframe = self._keyframe(gray, pose, context, frame.index, lost)
        self._wait(frame.timestamp, start)
        diag.update(keyframe=is_keyframe, tracking_lost=lost, predicted=lost,
                    ms=1000.0 * (time.perf_counter() - start))
        return TrackResult(pose=pose, is_keyframe=is_keyframe, tracking_lost=lost, landmarks=landmarks,
                           diagnostics=diag)

    def _start(self, frame: Frame) -> None:
        """A new ORB-SLAM3 system for a new sequence (or a new image size)."""
        self._stop()
        self._settings = write_settings(self._folder / "orbslam3.yaml", frame.intrinsics, self.fps, self.orb)
        self._slam = SlamProcess(str(self.vocabulary), str(self._settings), self.console_log)
        self._size = (frame.width, frame.height)
        self._last: np.ndarray | None = None  # ORB-SLAM3's world_T_cam of the previous frame, None when lost
        self._velocity = np.eye(4)
        self._previous_time: float | None = None
        self._first = True
        self._restarts = 0

    def _track(self, gray: np.ndarray, timestamp: float) -> Tracked:
        """ORB-SLAM3's result; a dead process is replaced (a new map) and the frame reported lost."""
        try:
            return self._slam.track(gray, timestamp)
        except RuntimeError as exc:
            self._restarts += 1
            if self._restarts > MAX_RESTARTS:
                raise RuntimeError(f"tracker=orbslam3: {exc}, {self._restarts} times in this sequence") from None
            self._slam.close()
            self._slam = SlamProcess(str(self.vocabulary), str(self._settings), self.console_log)
            self._last = None
            return Tracked("RESTARTED", None, 0, False, np.zeros((0, 3)))

    def _keyframe(self, gray, pose, context: TrackingContext, index: int, lost: bool) -> bool:
        if self._first:
            self._first = False
            self._reset_gate(gray)
            return True
        if lost:
            return False
        since = index - context.keyframe_index if context.keyframe_index is not None else 0
        if not self.gate.is_keyframe(self.gate.flow_px(gray), pose, context.keyframe_pose, since):
            return False
        self._reset_gate(gray)
        return True

    def _reset_gate(self, gray: np.ndarray) -> None:
        corners = cv2.goodFeaturesToTrack(gray, maxCorners=self.gate.max_points, qualityLevel=0.01, minDistance=8)
        self.gate.reset(gray, np.zeros((0, 2)) if corners is None else corners.reshape(-1, 2))

    def _wait(self, timestamp: float, start: float) -> None:
        """Give ORB-SLAM3's mapping threads ``pace`` of the frame interval, as a live camera would."""
        if self._previous_time is not None and self.pace > 0:
            interval = max(0.0, float(timestamp) - self._previous_time)
            time.sleep(max(0.0, self.pace * interval - (time.perf_counter() - start)))
        self._previous_time = float(timestamp)

    def _stop(self) -> None:
        if self._slam is not None:
            self._slam.close()
            self._slam = None

    def close(self) -> None:
        self._stop()
        shutil.rmtree(self._folder, ignore_errors=True)
