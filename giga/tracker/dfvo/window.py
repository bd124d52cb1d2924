"""The tracker's window of recent keyframes, their shared tracks, and the bundle adjustment over them.

Each keyframe brings its pose in the tracker's odometry frame, its keypoints, the track id of each
(a track is one surface point followed from match to match) and the tracker's current structure
in its camera frame. Tracks seen by two or more keyframes of the window become the points of the
bundle adjustment, starting from their last refined position, else from the new keyframe's
structure. The oldest keyframes are held fixed, so the window refines only the newest motion and
the structure while keeping the scale already decided.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from giga.checkpoint import Stateful
from giga.geometry import inverse, transform_points
from giga.tracker.dfvo.bundle import bundle_adjust
from giga.tracker.dfvo.smoother import FrameSmoother

#: An adjustment may move the new keyframe by at most this fraction of its baseline to the previous
#: keyframe; further, it contradicts the tracker's motion and is not taken. (Not one frame's motion:
#: at walking speed window keyframes are tens of frames apart.)
MAX_SHIFT = 0.5
#: Frames the smoother keeps at most (bounded memory when window keyframes are far apart: a long stop).
SMOOTHED_FRAMES = 2000


@dataclass(frozen=True)
class WindowSettings:
    """Bundle adjustment of recent keyframes, with depth=none (``tracker.window``)."""

    size: int = 12  # keyframes and their tracks adjusted together (0: off)
    fixed: int = 2  # the oldest ones are held fixed: they keep the gauge and the scale
    iterations: int = 5  # Levenberg-Marquardt iterations per keyframe
    huber_px: float = 1.5  # robust (Huber) reprojection loss beyond this
    max_error_px: float = 3.0  # observations further off leave their track
    # a new window keyframe once this much parallax has built up since the last (px): spaced by
    # translation, not by the keyframe gate, which fires at every frame in a turn
    parallax_px: float = 20.0
    # the focal length is refined with the window, under a prior of this relative standard deviation
    # around the calibration's (0: the calibration is trusted)
    focal_sigma: float = 0.1
    # the frames between window keyframes are re-estimated after each adjustment under a
    # constant-velocity prior: the standard deviation of the change of velocity per frame, relative
    # to the speed (0: off, each frame keeps the pose its own pair gave)
    smoothing: float = 0.1

    def __post_init__(self) -> None:
        if self.size and (self.fixed < 2 or self.size <= self.fixed):
            raise ValueError("window.fixed must be >= 2 (position, rotation and scale) and below window.size")
        if not self.smoothing >= 0:
            raise ValueError("window.smoothing must be >= 0 (0: off)")
        if not self.focal_sigma >= 0:
            raise ValueError("window.focal_sigma must be >= 0 (0: the calibration's focal length is trusted)")

    def window(self) -> KeyframeWindow:
        return KeyframeWindow(self)

    def smoother(self) -> FrameSmoother:
        return FrameSmoother(self.smoothing if self.size else 0.0, self.huber_px, SMOOTHED_FRAMES)


@dataclass
class WindowKeyframe:
    odom_T_cam: np.ndarray  # [4, 4]
    keypoints: np.ndarray  # [N, 2] px
    track_ids: np.ndarray  # [N] int64, -1 = no track
    index: int = -1  # the frame's index in the sequence


@dataclass(frozen=True)
class WindowUpdate:
    odom_T_cam: np.ndarray  # [4, 4] the newest keyframe, refined
    points: np.ndarray  # [N, 3] its structure in its camera frame (nan = unknown), refined
    n_points: int  # points adjusted
    n_outliers: int  # observations dropped as outliers
    error_px: float  # median reprojection error after the adjustment
    focal: float = 1.0  # the multiplier of the calibration's focal lengths the window found (1: not refined)
    shift: float = 0.0  # how far the adjustment moved the newest keyframe from the tracker's pose
    accepted: bool = True  # False: the adjustment contradicted the tracker's motion and was not taken


class KeyframeWindow(Stateful):
    """A sliding window of ``size`` keyframes; the oldest ``fixed`` hold the gauge and the scale."""

    STATE = ("_keyframes", "_ids", "_positions")

    def __init__(self, settings: WindowSettings = WindowSettings(), min_observations: int = 2):
        self.size, self.fixed, self.iterations = settings.size, settings.fixed, settings.iterations
        self.huber_px, self.max_error_px = settings.huber_px, settings.max_error_px
        self.focal_sigma, self.min_observations = settings.focal_sigma, min_observations
        self.reset()

    @property
    def enabled(self) -> bool:
        return self.size > 0

    def reset(self) -> None:
        self._keyframes: deque[WindowKeyframe] = deque(maxlen=max(self.size, 1))
        self._ids = np.zeros(0, np.int64)  # refined tracks, sorted
        self._positions = np.zeros((0, 3))  # [T, 3] their odometry-frame positions

    def keyframe_poses(self) -> dict[int, np.ndarray]:
        """Frame index -> refined ``odom_T_cam`` of every keyframe in the window."""
        return {kf.index: kf.odom_T_cam for kf in self._keyframes}

    def tracks(self) -> tuple[np.ndarray, np.ndarray]:
        """(track ids [T] sorted, odometry-frame positions [T, 3]) of the refined tracks."""
        return self._ids, self._positions

    def add(self, odom_T_cam: np.ndarray, keypoints: np.ndarray, track_ids: np.ndarray, points: np.ndarray,
            K: np.ndarray, focal: float = 1.0, index: int = -1) -> WindowUpdate | None:
        """Add a keyframe and adjust the window; None while too few keyframes are in it. An adjustment
        that contradicts the tracker's motion (``MAX_SHIFT``) or is non-finite is not taken, and the
        keyframe does not join. ``K`` is the calibration, ``focal`` the multiplier of its focal lengths
        the structure was made with."""
        if not self.enabled:
            return None
        new = WindowKeyframe(odom_T_cam.copy(), keypoints, track_ids.copy(), index)
        if len(self._keyframes) < self.fixed:
            self._keyframes.append(new)
            return None
        baseline = float(np.linalg.norm(odom_T_cam[:3, 3] - self._keyframes[-1].odom_T_cam[:3, 3]))
        kfs = [*self._keyframes, new][-self.size:]
        cam = np.concatenate([np.full(len(kf.track_ids), i) for i, kf in enumerate(kfs)])
        ids = np.concatenate([kf.track_ids for kf in kfs])
        pixels = np.concatenate([kf.keypoints for kf in kfs])
        slot = np.concatenate([np.arange(len(kf.track_ids)) for kf in kfs])
        tracked = ids >= 0
        cam, ids, pixels, slot = cam[tracked], ids[tracked], pixels[tracked], slot[tracked]
        unique, pt, counts = np.unique(ids, return_inverse=True, return_counts=True)
        X0 = self._initial_positions(unique, track_ids, points, odom_T_cam)
        use = (counts >= self.min_observations)[pt] & np.isfinite(X0[pt, 0])
        if not use.any():  # nothing shared yet: the keyframe joins, there is nothing to adjust
            self._keyframes.append(new)
            return None
        # Re-index the points that take part.
        kept_tracks, pt_kept = np.unique(pt[use], return_inverse=True)
        cam_T_odom = np.stack([inverse(kf.odom_T_cam) for kf in kfs])
        fixed = np.arange(len(kfs)) < self.fixed
        result = bundle_adjust(cam_T_odom, X0[kept_tracks], cam[use], pt_kept, pixels[use], K, fixed,
                               iterations=self.iterations, huber_px=self.huber_px, focal=focal,
                               focal_sigma=self.focal_sigma)
        shift = float(np.linalg.norm(inverse(result.cam_T_world[-1])[:3, 3] - odom_T_cam[:3, 3]))
        if not (np.isfinite(result.cam_T_world).all() and shift <= MAX_SHIFT * baseline):
            # the adjustment contradicts the tracker's motion: the window stays as it was
            return WindowUpdate(odom_T_cam.copy(), points, 0, 0, float("nan"), focal, shift, accepted=False)
        self._keyframes.append(new)
        for kf, T in zip(kfs, result.cam_T_world, strict=True):
            kf.odom_T_cam = inverse(T)
        outlier = ~(result.errors_px <= self.max_error_px)
        cam_u, slot_u = cam[use], slot[use]
        for i, kf in enumerate(kfs):  # outlying observations leave their track
            drop = outlier & (cam_u == i)
            kf.track_ids[slot_u[drop]] = -1
        self._ids, self._positions = unique[kept_tracks], result.points
        newest = kfs[-1]
        refined_points = points.copy()
        in_newest = cam_u == len(kfs) - 1
        good = in_newest & ~outlier
        X_cam = transform_points(result.cam_T_world[-1], result.points[pt_kept[good]])
        refined_points[slot_u[good]] = X_cam
        refined_points[slot_u[in_newest & outlier]] = np.nan
        errors = result.errors_px[np.isfinite(result.errors_px)]
        return WindowUpdate(newest.odom_T_cam.copy(), refined_points, len(kept_tracks),
                            int(outlier.sum()), float(np.median(errors)) if len(errors) else float("nan"),
                            self._believable(result.focal, focal), shift)

    def _believable(self, found: float, before: float) -> float:
        """The window's focal multiplier, unless it is beyond three standard deviations of the prior
        (a degenerate window, a scene of moving objects): then the one before."""
        return found if np.isfinite(found) and abs(found - 1.0) <= 3.0 * self.focal_sigma else before

    def _initial_positions(self, unique: np.ndarray, track_ids: np.ndarray, points: np.ndarray,
                           odom_T_cam: np.ndarray) -> np.ndarray:
        """[T, 3] odometry-frame start of each track: its refined position, else the new keyframe's point."""
        X0 = np.full((len(unique), 3), np.nan)
        known = track_ids >= 0
        fresh = transform_points(odom_T_cam, points[known])
        where = np.searchsorted(unique, track_ids[known])
        X0[where] = fresh
        if len(self._ids):
            pos = np.searchsorted(self._ids, unique)
            hit = (pos < len(self._ids)) & (self._ids[np.minimum(pos, len(self._ids) - 1)] == unique)
            X0[hit] = self._positions[pos[hit]]
        return X0
