"""Tracker ``dfvo``: GigaSLAM's DF-VO-style front end on sparse feature matches.

Per frame: extract features once (they serve as the reference of the next step), match them
against the reference view (the last view whose motion was measured with enough parallax), fit
essential matrix vs homography by GRIC (``two_view``), and measure the parallax: the median
displacement of the matches once the fitted rotation is taken out. Then

1. parallax below ``stationary_px`` -> "stationary": the camera turned at most, it did not move;
   the reference is kept so that parallax can build up, and the scale is not touched;
2. parallax below ``min_parallax_px`` -> "low_parallax": the motion comes from PnP against the
   reference's points of known depth (``pnp``), which needs no parallax, and the reference and
   its structure are kept; before the monocular scale exists, the unit-free E direction stands in;
3. enough parallax: a valid E gives the rotation and the direction of travel, whose length comes
   from ``scale`` -- the depth model's depth when there is one, else the tracker's own structure
   (the first such pair sets the monocular unit); when H wins, E fails cheirality or the scale fit
   fails, PnP; the current view becomes the reference with its triangulated structure;
4. a motion whose speed jumps beyond ``max_speed_ratio`` of the recent speed is rejected (PnP is
   tried instead) and, failing that, predicted at constant velocity and flagged ``predicted``;
5. nothing fits -> "lost": a constant-velocity prediction, flagged, and the reference is kept so
   that the next good frame is matched against the last good one.

Without a depth model, at each keyframe whose motion was measured, the window (``window``)
bundle-adjusts the recent keyframes and the tracks they share, refining the new keyframe's pose and its structure: the
monocular scale is then carried by points seen from many viewpoints, not re-estimated pair by pair.
The window refines the focal length as well (``window.focal_sigma``), and every later view uses
the refined one: a calibration a percent off makes each turn add scale. After each adjustment the
frames among the window's keyframes are smoothed (``smoother``: their matches to the refined
tracks and a constant-velocity prior, ``window.smoothing``) and returned as ``TrackResult.revised``.

The figures of each frame (frames.jsonl's tracker columns) are ``DFVODiagnostics``.

Monocular scale (``depth=None``): the first pair with ``min_parallax_px`` of parallax sets the unit
(its translation has length ``parallax / min_parallax_px``, and so do the frames before it). Each
pair triangulates its matches in that unit; the points ride along with their keypoints (fused
with later triangulations, weighted by parallax) and the next pair's unit translation is scaled so
that the points it re-triangulates keep their depths. After a reset (a long loss) the last speed
sets the unit again. Noisy matches (DISK's pixel-grid keypoints, ORB) are refined to sub-pixel by
Lucas-Kanade first (``refine``), or their noise would become scale drift.

Poses: the tracker keeps its own odometry frame; each frame's pose is the orchestrator's previous
pose (corrected after loop closures) composed with the odometry motion since the previous frame.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np

from giga.checkpoint import Stateful
from giga.geometry import inverse, is_finite_pose, make_pose, project_to_se3, se3_exp, se3_log, transform_points
from giga.interfaces import Tracker
from giga.settings import settings
from giga.tracker.dfvo.diagnostics import DFVODiagnostics
from giga.tracker.dfvo.flow_gate import KeyframeSettings
from giga.tracker.dfvo.pnp import PnPSettings, backproject, solve_pnp
from giga.tracker.dfvo.refine import refine_matches
from giga.tracker.dfvo.scale import ScaleSettings, depth_at, fit_scale
from giga.tracker.dfvo.two_view import (
    StructureSettings,
    TwoView,
    TwoViewSettings,
    epipolar_inliers,
    estimate_two_view,
    match_noise_px,
    rotation_free_flow,
    triangulate,
)
from giga.tracker.dfvo.window import WindowSettings
from giga.tracker.features.base import FeatureBackend, Features, to_gray
from giga.tracker.outcome import Lost
from giga.types import DepthPrediction, Frame, TrackingContext, TrackResult

#: Accepted speeds remembered for the jump check: the recent ones, and a longer history for a floor.
RECENT_SPEEDS, TYPICAL_SPEEDS = 5, 50
#: Models whose translation was measured (the others are guesses or standing still).
MEASURED = ("init", "E", "PnP", "low_parallax")
#: A speed jump is real when PnP and the scale fit agree on the length within this fraction.
CONFIRM_TOLERANCE = 0.15


@dataclass
class _View:
    """One tracked image and what later steps reuse of it."""

    features: Features  # as extracted (the backend reports keypoints in frame pixels)
    keypoints: np.ndarray  # [N, 2] float64
    gray: np.ndarray  # [H, W] uint8, for the flow gate
    depth: np.ndarray | None  # [H, W] prior depth, 0 = invalid; None without a depth model
    K: np.ndarray  # [3, 3] the calibration with the tracker's focal length (``calibration`` times the window's focal)
    calibration: np.ndarray  # [3, 3] as the dataset gives it
    points: np.ndarray  # [N, 3] structure in this camera's frame (tracker units), nan = unknown
    weights: np.ndarray  # [N] confidence of each point: summed squared parallax (rad^2), 0 = unknown
    track_ids: np.ndarray  # [N] int64: the track each keypoint continues, -1 = none yet
    index: int  # the frame's index in the sequence


@dataclass(frozen=True)
class _Motion:
    ref_T_cur: np.ndarray  # [4, 4]
    model: str  # "init" | "E" | "H" | "PnP" | "stationary" | "low_parallax" | "initialising" | "predicted"
    n_inliers: int
    scale: float | None  # length given to the unit E translation
    structure: tuple[np.ndarray, np.ndarray, np.ndarray] | None  # (points, weights, track ids); None: keep the ref


class DFVOTracker(Tracker, Stateful):
    """Feature-based DF-VO: E/H by GRIC, depth-fitted scale, PnP fallback, flow keyframe gate, BA window.

    Defaults are the authors' tracking settings; ``giga-plugins --settings tracker/dfvo`` lists them
    with what each means.
    """

    STATE = ("_ref", "_odom_ref", "_odom_prev", "_since_ref", "_velocity", "_speeds", "_scaled", "_lost", "_refine",
             "_next_track", "_window_parallax", "_focal", "gate", "window", "smoother")

    def __init__(
        self,
        features: FeatureBackend,  # keypoints and matches: the tracker/features group (giga-plugins lists them)
        min_matches: int = 30,  # fewer matches to the reference: the frame is lost (constant-velocity prediction)
        min_inliers: int = 20,  # fewer model inliers: the model is not trusted
        # parallax (median match displacement with the rotation taken out) below this: no motion
        stationary_px: float = 0.15,
        # less parallax: PnP on the reference's points, which stays the reference (the scale is neither
        # measured nor updated); the first pair with more sets the monocular unit
        min_parallax_px: float = 4.0,
        # a motion faster than this times the recent speed (or, from E, slower than 1/this) is a jump:
        # PnP instead, else a constant-velocity prediction (inf: no check)
        max_speed_ratio: float = 1.3,
        max_match_depth_m: float = 65.0,  # matches whose prior depth is at least this are dropped (0: keep all)
        max_lost_frames: int = 10,  # after this many lost frames in a row, restart from the current one
        # matches noisier than this (MAD on the first pair; DISK and ORB are noisier than SIFT) are refined
        # to sub-pixel by Lucas-Kanade (0: always, inf: never)
        refine_noise_px: float = 0.3,
        two_view: TwoViewSettings = TwoViewSettings(),  # E against H by GRIC
        structure: StructureSettings = StructureSettings(),  # which matches of a pair become points
        scale: ScaleSettings = ScaleSettings(),  # the fit of a unit translation's length to the prior depth
        pnp: PnPSettings = PnPSettings(),  # the fallback motion from the reference's points of known depth
        keyframes: KeyframeSettings = KeyframeSettings(),  # a keyframe when any criterion that is on is met
        # depth=none: bundle adjustment over recent keyframes and their tracks (size 0: off)
        window: WindowSettings = WindowSettings(),
    ):
        if not isinstance(features, FeatureBackend):
            raise TypeError(f"features must be a FeatureBackend, got {type(features).__name__}")
        if min_matches < 8 or min_inliers < 5:
            raise ValueError("min_matches must be >= 8 and min_inliers >= 5")
        if not 0 <= stationary_px <= min_parallax_px:
            raise ValueError("tracker.stationary_px must be >= 0 and at most tracker.min_parallax_px")
        if max_speed_ratio <= 1:
            raise ValueError("tracker.max_speed_ratio must be > 1 (.inf: no jump check)")
        self.features = features
        self.min_matches, self.min_inliers = min_matches, min_inliers
        self.stationary_px, self.min_parallax_px, self.max_speed_ratio = stationary_px, min_parallax_px, max_speed_ratio
        self.max_match_depth_m = max_match_depth_m
        self.max_lost_frames, self.refine_noise_px = max_lost_frames, refine_noise_px
        self.two_view = settings(TwoViewSettings, two_view, "tracker.two_view")
        self.structure = settings(StructureSettings, structure, "tracker.structure")
        self.scale = settings(ScaleSettings, scale, "tracker.scale")
        self.pnp = settings(PnPSettings, pnp, "tracker.pnp")
        self.gate = settings(KeyframeSettings, keyframes, "tracker.keyframes").gate()
        window_settings = settings(WindowSettings, window, "tracker.window")
        self.window, self.window_parallax_px = window_settings.window(), window_settings.parallax_px
        self.smoother = window_settings.smoother()
        self._reset()

    def describe(self) -> str:
        """With its feature backend (the precision path DISK+LightGlue took, in ``metrics.json``) and
        the focal length the window found, once it refined one (a calibration to check when far off)."""
        focal = "" if self._focal == 1.0 else f", focal length x{self._focal:.3f} of the calibration's"
        return f"{super().describe()}({self.features.describe()}{focal})"

    def _reset(self) -> None:
        self._ref: _View | None = None  # the last view whose motion was measured with parallax
        self._odom_ref = np.eye(4)  # odom_T_cam of the reference
        self._odom_prev = np.eye(4)  # odom_T_cam reported for the previous frame
        self._since_ref = 0  # frames since the reference
        self._velocity = np.eye(4)  # prev_T_cur per frame, for predictions
        self._speeds: deque[float] = deque(maxlen=TYPICAL_SPEEDS)  # accepted per-frame speeds while moving
        self._scaled = False  # monocular: has the unit been set (does the structure have a scale)?
        self._lost = 0  # consecutive lost frames
        self._refine: bool | None = None  # LK-refine matches? Decided on the first pair by their noise
        self._next_track = 0
        self._window_parallax = np.inf  # parallax since the window's newest keyframe (px)
        self._focal = 1.0  # multiplier of the calibration's focal lengths (the window refines it)
        self.window.reset()
        self.smoother.reset()

    # -- per frame ---------------------------------------------------------------------------
    def track(self, frame: Frame, depth: DepthPrediction | None, context: TrackingContext) -> TrackResult:
        start = time.perf_counter()
        if context.previous_pose is None:  # a new sequence
            self._reset()
        previous = np.eye(4) if context.previous_pose is None else np.asarray(context.previous_pose, np.float64)
        view = self._observe(frame, depth)
        diag = DFVODiagnostics(n_keypoints=len(view.keypoints))

        if self._ref is None:
            if len(view.keypoints) < self.min_matches:
                return self._lost_result(previous, view, diag, "too few keypoints to start", start)
            self._start(view, np.eye(4))
            self._scaled = depth is not None
            self.gate.reset(view.gray, view.keypoints, view.features.scores)
            diag.model = "init"
            return self._result(previous, np.eye(4), True, view.points, diag, start)

        self._since_ref += 1
        motion = self._estimate(self._ref, view, diag)
        if isinstance(motion, Lost):
            return self._lost_result(previous, view, diag, motion.reason, start)
        odom = self._odom_ref @ motion.ref_T_cur
        if not is_finite_pose(odom):
            return self._lost_result(previous, view, diag, "non-finite motion", start)
        self._lost = 0
        if motion.model == "stationary":  # nothing moved: speeds after the stop count from here
            self._since_ref = 0
        landmarks = self._ref.points
        if motion.structure is not None:  # the current view becomes the reference
            view.points, view.weights, view.track_ids = motion.structure
            self._ref, self._odom_ref, self._since_ref = view, odom, 0
            landmarks = view.points
        flow = self.gate.flow_px(view.gray)
        since = frame.index - context.keyframe_index if context.keyframe_index is not None else 0
        pose = previous @ inverse(self._odom_prev) @ odom
        is_keyframe = self.gate.is_keyframe(flow, pose, context.keyframe_pose, since)
        if is_keyframe:
            self.gate.reset(view.gray, view.keypoints, view.features.scores)
        self._smooth_later(view, odom, anchor=motion.model == "stationary")
        revised = {}
        if motion.structure is not None and view.depth is None:
            # Monocular only: with a depth model the scale is measured at every frame (and the window
            # made the street with exact depth worse, docs/benchmarks.md). Window keyframes are spaced
            # by parallax, not by the keyframe gate's flow: in a turn the gate fires at every frame,
            # and a window of frames a few centimetres apart cannot hold the scale.
            self._window_parallax += diag.parallax_px or 0.0
            if self._window_parallax >= self.window_parallax_px:
                self._window_parallax = 0.0
                odom, revised = self._adjust(view, odom, diag)
                landmarks = view.points
        self._remember_speed(odom, motion.model)
        diag.predicted = motion.model == "predicted"
        diag.model, diag.n_inliers, diag.scale = motion.model, motion.n_inliers, motion.scale
        diag.flow_px = flow if np.isfinite(flow) else None
        return self._result(previous, odom, is_keyframe, landmarks, diag, start, revised=revised)

    def _smooth_later(self, view: _View, odom: np.ndarray, anchor: bool = False, lost: bool = False) -> None:
        """Keep the frame for the smoother: its pose and its matches to tracks (none when lost, none
        needed by an anchor, which stays where it is)."""
        tracked = (view.track_ids >= 0) & (not lost) & (not anchor)
        self.smoother.add(view.index, odom, view.keypoints[tracked], view.track_ids[tracked], anchor)

    def _start(self, view: _View, odom: np.ndarray) -> None:
        view.track_ids = self._new_tracks(len(view.keypoints))
        self._ref, self._odom_ref, self._since_ref = view, odom, 0
        self._window_parallax = np.inf
        self.window.reset()
        self.smoother.reset()

    def _new_tracks(self, n: int) -> np.ndarray:
        ids = np.arange(self._next_track, self._next_track + n, dtype=np.int64)
        self._next_track += n
        return ids

    def _adjust(self, view: _View, odom: np.ndarray, diag: DFVODiagnostics) -> tuple[np.ndarray, dict[int, np.ndarray]]:
        """Bundle-adjust the window with this new keyframe, then smooth the frames among the window's
        keyframes: its refined odometry pose, and the earlier frames' (frame index -> odom_T_cam)."""
        update = self.window.add(odom, view.keypoints, view.track_ids, view.points, view.calibration, self._focal,
                                 view.index)
        if update is None:
            return odom, {}
        if not update.accepted:
            diag.window_rejected = True
            return odom, {}
        view.points = update.points
        view.weights = np.where(np.isfinite(view.points[:, 0]), view.weights, 0.0)
        self._odom_ref = update.odom_T_cam
        if self.window.focal_sigma > 0:
            self._focal = diag.focal_scale = update.focal
        diag.window_points, diag.window_outliers = update.n_points, update.n_outliers
        diag.window_error_px, diag.window_shift = update.error_px, update.shift
        K = self._focal_K(view.calibration)  # with the focal length this adjustment refined
        revised = self.smoother.smooth(self.window.keyframe_poses(), *self.window.tracks(), K)
        revised.pop(view.index, None)  # this frame's pose is the answer itself
        diag.smoothed = len(revised) or None
        return update.odom_T_cam, revised

    def _remember_speed(self, odom: np.ndarray, model: str) -> None:
        """Velocity for predictions; measured speeds (not guesses, not standing still) for the jump check."""
        step = inverse(self._odom_prev) @ odom
        self._velocity = se3_exp(se3_log(step))
        speed = float(np.linalg.norm(step[:3, 3]))
        if model in MEASURED and speed > 0:
            self._speeds.append(speed)

    def _speed_limits(self) -> tuple[float, float] | None:
        """(lowest, highest) believable speed per frame, or None while there is no history."""
        if not self._speeds or not np.isfinite(self.max_speed_ratio):
            return None
        recent, typical = self._speed_now(), float(np.median(self._speeds))
        return recent / self.max_speed_ratio, self.max_speed_ratio * max(recent, 0.25 * typical)

    def _lost_result(self, previous: np.ndarray, view: _View, diag: DFVODiagnostics, reason: str,
                     start: float) -> TrackResult:
        """Constant-velocity prediction; the reference stays unless the loss has lasted too long."""
        odom = self._odom_prev @ self._velocity
        self._lost += 1
        if self._ref is not None and self._lost >= self.max_lost_frames and len(view.keypoints) >= self.min_matches:
            self._start(view, odom)  # re-initialise here (the last speed sets the monocular unit)
            self._scaled = view.depth is not None
        diag.model, diag.reason, diag.predicted = "lost", reason, True
        self._smooth_later(view, odom, lost=True)
        return self._result(previous, odom, False, None, diag, start, lost=True)

    def _result(self, previous, odom, is_keyframe, points, diag, start, lost=False, revised=None) -> TrackResult:
        # Re-orthonormalised at every frame: composing poses with their inverses doubles a rotation's
        # departure from orthonormality each time, so rounding errors would grow without bound.
        odom = project_to_se3(odom)
        world_T_odom = previous @ inverse(self._odom_prev)
        pose = project_to_se3(world_T_odom @ odom)
        self._odom_prev = odom
        landmarks = None if points is None else points[np.isfinite(points[:, 0])].astype(np.float32)
        earlier = {i: project_to_se3(world_T_odom @ T) for i, T in (revised or {}).items()}
        diag.ms = 1000.0 * (time.perf_counter() - start)
        return TrackResult(pose=np.asarray(pose, np.float64), is_keyframe=is_keyframe, tracking_lost=lost,
                           landmarks=landmarks, diagnostics=diag.as_row(), revised=earlier)

    # -- one view ----------------------------------------------------------------------------
    def _focal_K(self, calibration: np.ndarray) -> np.ndarray:
        """The calibration with the focal lengths the window has refined."""
        K = calibration.copy()
        K[0, 0] *= self._focal
        K[1, 1] *= self._focal
        return K

    def _observe(self, frame: Frame, depth: DepthPrediction | None) -> _View:
        features = self.features.extract(frame.image)
        prior = None
        if depth is not None:
            prior = np.where(depth.valid_mask(), depth.depth, 0.0).astype(np.float32)
            if prior.shape != (frame.height, frame.width):
                prior = cv2.resize(prior, (frame.width, frame.height), interpolation=cv2.INTER_NEAREST)
        keypoints = np.asarray(features.keypoints, np.float64).reshape(-1, 2)
        n = len(keypoints)
        calibration = frame.intrinsics.K
        return _View(features, keypoints, to_gray(frame.image), prior, self._focal_K(calibration), calibration,
                     np.full((n, 3), np.nan), np.zeros(n), np.full(n, -1, np.int64), frame.index)

    # -- one pair ----------------------------------------------------------------------------
    def _estimate(self, ref: _View, cur: _View, diag: DFVODiagnostics) -> _Motion | Lost:
        """The motion ref -> cur, or why there is none."""
        matches = self.features.match(ref.features, cur.features)  # [M, 2]
        if cur.depth is not None and self.max_match_depth_m > 0 and len(matches):
            matches = matches[depth_at(cur.depth, cur.keypoints[matches[:, 1]]) < self.max_match_depth_m]
        diag.n_matches = len(matches)
        if len(matches) < self.min_matches:
            return Lost("too few matches")
        K = cur.K
        p_ref, p_cur = ref.keypoints[matches[:, 0]], cur.keypoints[matches[:, 1]]
        if self._refine is None:  # decided once per sequence, so that tracks stay consistent
            noise = match_noise_px(p_ref, p_cur, K)
            self._refine = bool(noise > self.refine_noise_px) if np.isfinite(noise) else None
            diag.match_noise_px = noise if np.isfinite(noise) else None
        if self._refine:
            p_cur = cur.keypoints[matches[:, 1]] = refine_matches(ref.gray, cur.gray, p_ref, p_cur)
        # the tracks the smoother follows (a view that becomes the reference gets its structure's instead)
        cur.track_ids[matches[:, 1]] = ref.track_ids[matches[:, 0]]

        monocular = ref.depth is None and cur.depth is None
        sigma = self.two_view.gric_adaptive_sigma
        adaptive = sigma == "always" or (sigma == "monocular" and monocular)
        tv = estimate_two_view(p_ref, p_cur, K, adaptive_sigma=adaptive, **self.two_view.arguments())
        if tv is None:
            return self._fallback(ref, cur, matches, None, diag) or Lost("no motion model fits the matches")
        diag.gric_e, diag.gric_h, diag.n_model_inliers = tv.gric_e, tv.gric_h, int(tv.inliers.sum())
        support = tv.inliers if tv.inliers.sum() >= self.min_inliers else np.ones(len(matches), bool)
        parallax = float(np.median(rotation_free_flow(p_ref[support], p_cur[support], K, tv.R)))
        diag.parallax_px = parallax
        if parallax < self.stationary_px:
            return _Motion(make_pose(tv.R, np.zeros(3)), "stationary", int(support.sum()), None, None)
        if parallax < self.min_parallax_px:
            return self._low_parallax(ref, matches, p_cur, tv, parallax)
        return self._parallax_motion(ref, cur, matches, tv, parallax, diag)

    def _low_parallax(self, ref: _View, matches, p_cur, tv: TwoView, parallax: float) -> _Motion:
        """Small motion: PnP on the reference's known points, keeping the reference; else a guess.

        Before the monocular scale exists the guess is the unit-free E direction with the length
        that the parallax stands for in the coming unit (``parallax / min_parallax_px``).
        """
        if self._scaled:
            pnp = self._pnp(ref, matches, p_cur, ref.K)
            limits = self._speed_limits()
            if pnp is not None and (limits is None or self._per_frame(pnp[0]) <= limits[1]):
                return _Motion(pnp[0], "low_parallax", int(pnp[1].sum()), None, None)
        direction = tv.t if tv.model == "E" else self._direction()
        if self._speeds:  # constant velocity
            return _Motion(make_pose(tv.R, direction * self._speed_now() * self._since_ref), "predicted",
                           int(tv.inliers.sum()), None, None)
        return _Motion(make_pose(tv.R, direction * parallax / self.min_parallax_px), "initialising",
                       int(tv.inliers.sum()), None, None)

    def _speed_now(self) -> float:
        """The recent measured speed per frame (1: the unit, before any)."""
        return float(np.median(list(self._speeds)[-RECENT_SPEEDS:])) if self._speeds else 1.0

    def _direction(self) -> np.ndarray:
        t = self._velocity[:3, 3]
        n = np.linalg.norm(t)
        return t / n if n > 0 else np.zeros(3)

    def _per_frame(self, ref_T_cur: np.ndarray) -> float:
        return float(np.linalg.norm(ref_T_cur[:3, 3])) / max(self._since_ref, 1)

    def _parallax_motion(self, ref: _View, cur: _View, matches, tv: TwoView, parallax: float,
                         diag: DFVODiagnostics) -> _Motion | Lost:
        """Enough parallax: E with its scale, else PnP, else H's rotation; the jump check on each."""
        K = cur.K
        p_ref, p_cur = ref.keypoints[matches[:, 0]], cur.keypoints[matches[:, 1]]
        e_valid = tv.model == "E" and tv.inliers.sum() >= self.min_inliers
        limits = self._speed_limits()
        if not e_valid and not self._scaled:  # nothing to measure a length with yet: keep waiting for a valid E
            return self._low_parallax(ref, matches, p_cur, tv, parallax)
        if e_valid:
            inl = np.flatnonzero(epipolar_inliers(p_ref, p_cur, K, tv.ref_T_cur, self.structure.threshold_px))
            X_unit, angles = triangulate(p_ref[inl], p_cur[inl], K, tv.ref_T_cur, self.structure.min_parallax_deg)
            if not self._scaled:  # the first pair with parallax sets the monocular unit
                scale = self._speed_now() * self._since_ref if self._speeds else parallax / self.min_parallax_px
                self._scaled = True
                return self._e_motion(ref, cur, matches, inl, tv, X_unit, angles, scale, "init")
            scale = self._scale(ref, cur, matches[inl], X_unit, tv.ref_T_cur)
            if scale is not None:
                per_frame = scale / max(self._since_ref, 1)
                if limits is None or limits[0] <= per_frame <= limits[1] or self._confirmed(ref, matches, p_cur, scale):
                    return self._e_motion(ref, cur, matches, inl, tv, X_unit, angles, scale, "E")
                diag.reason = f"scale jump ({per_frame:.3g} per frame against {limits[0]:.3g}-{limits[1]:.3g})"
        fallback = self._fallback(ref, cur, matches, tv, diag, predict=not e_valid)
        if fallback is not None or not e_valid:
            return fallback or Lost("no motion model fits the matches")
        diag.scale_from = "speed"  # direction measured, length not: the recent speed
        return self._e_motion(ref, cur, matches, inl, tv, X_unit, angles, self._speed_now() * self._since_ref, "E")

    def _confirmed(self, ref: _View, matches: np.ndarray, p_cur: np.ndarray, scale: float) -> bool:
        """Is a sudden change of speed real? PnP on the reference's points measures the length
        independently of the scale fit; when both agree (dropped frames, a hard brake), it is."""
        pnp = self._pnp(ref, matches, p_cur, ref.K)
        if pnp is None:
            return False
        length = float(np.linalg.norm(pnp[0][:3, 3]))
        return abs(np.log(max(length, 1e-12) / scale)) < np.log1p(CONFIRM_TOLERANCE)

    def _fallback(self, ref: _View, cur: _View, matches, tv: TwoView | None, diag: DFVODiagnostics,
                  predict: bool = True) -> _Motion | None:
        """PnP on the reference's known points; else (``predict``) H's rotation or a constant-velocity prediction."""
        K = cur.K
        p_ref, p_cur = ref.keypoints[matches[:, 0]], cur.keypoints[matches[:, 1]]
        limits = self._speed_limits()
        pnp = self._pnp(ref, matches, p_cur, K) if self._scaled else None
        if pnp is not None and (limits is None or self._per_frame(pnp[0]) <= limits[1]):
            T, inliers = pnp
            inl = np.flatnonzero(epipolar_inliers(p_ref, p_cur, K, T, self.structure.threshold_px) | inliers)
            X, angles = triangulate(p_ref[inl], p_cur[inl], K, T, self.structure.min_parallax_deg)
            return _Motion(T, "PnP", int(inliers.sum()), None, self._structure(ref, cur, matches, inl, T, X, angles))
        if not predict or tv is None or tv.inliers.sum() < self.min_inliers:
            return None
        if self._speeds:  # the rotation is measured, the translation is not: constant velocity, reference kept
            return _Motion(make_pose(tv.R, self._velocity[:3, 3] * self._since_ref), "predicted",
                           int(tv.inliers.sum()), None, None)
        if tv.model == "H":  # turning on the spot, as far as anything here can tell
            T = make_pose(tv.R, np.zeros(3))
            inl = np.flatnonzero(tv.inliers)
            return _Motion(T, "H", len(inl), None, self._structure(ref, cur, matches, inl, T))
        return None

    def _e_motion(self, ref, cur, matches, inl, tv, X_unit, angles, scale, model) -> _Motion:
        T = make_pose(tv.R, tv.t * scale)
        structure = self._structure(ref, cur, matches, inl, T, X_unit * scale, angles)
        return _Motion(T, model, int(tv.inliers.sum()), scale, structure)

    def _scale(self, ref: _View, cur: _View, matches: np.ndarray, X_unit: np.ndarray,
               ref_T_cur: np.ndarray) -> float | None:
        """Length of the unit translation: from prior depth, else from the reference's structure."""
        if ref.depth is not None or cur.depth is not None:
            tri, prior = [], []
            X_cur = transform_points(inverse(ref_T_cur), X_unit)
            for view, idx, X in ((ref, matches[:, 0], X_unit), (cur, matches[:, 1], X_cur)):
                if view.depth is None:
                    continue
                pts = view.keypoints[idx]
                d = depth_at(view.depth, pts)
                lo, hi = self.scale.min_depth_m, self.scale.max_depth_m
                keep = (pts[:, 1] >= self.scale.min_row * view.depth.shape[0]) & (d > lo) & (d <= hi)
                tri.append(X[keep, 2])
                prior.append(d[keep])
            fit = fit_scale(np.concatenate(tri), np.concatenate(prior), self.scale.threshold, self.scale.min_points)
            return None if fit is None else fit.scale
        known = ref.points[matches[:, 0], 2]  # [M] depths of the reference's structure
        fit = fit_scale(X_unit[:, 2], known, self.scale.threshold, self.scale.min_points)
        return None if fit is None else fit.scale

    def _pnp(self, ref: _View, matches: np.ndarray, p_cur: np.ndarray, K: np.ndarray):
        """PnP against the reference's prior depth (<= pnp.max_depth_m), else its structure."""
        if ref.depth is not None:
            p_ref = ref.keypoints[matches[:, 0]]
            d = depth_at(ref.depth, p_ref)
            ok = (d > 0) & (d <= self.pnp.max_depth_m)
            points = backproject(p_ref[ok], d[ok], K)
        else:
            points = ref.points[matches[:, 0]]
            ok = np.isfinite(points[:, 0])
            points = points[ok]
        found = solve_pnp(points, p_cur[ok], K, threshold_px=self.pnp.threshold_px, iterations=self.pnp.iterations,
                          min_inliers=self.min_inliers)
        if found is None:
            return None
        inliers = np.zeros(len(matches), dtype=bool)
        inliers[np.flatnonzero(ok)[found[1]]] = True
        return found[0], inliers

    def _structure(self, ref: _View, cur: _View, matches: np.ndarray, inl: np.ndarray, ref_T_cur: np.ndarray,
                   X_ref: np.ndarray | None = None, parallax: np.ndarray | None = None):
        """(points [N_cur, 3], weights [N_cur], track ids [N_cur]) of the current view.

        Each inlier match carries its reference point and track over, the point fused with its new
        triangulation ``X_ref`` (ref frame) in proportion to their squared parallax: a point's depth
        improves as the camera passes it, and points that live long anchor the monocular scale.
        """
        cur_T_ref = inverse(ref_T_cur)
        i_ref, i_cur = matches[inl, 0], matches[inl, 1]
        X, w = transform_points(cur_T_ref, ref.points[i_ref]), ref.weights[i_ref]  # [M, 3], [M]
        if X_ref is not None:
            X_new, w_new = transform_points(cur_T_ref, X_ref), parallax**2
            total = w + w_new
            with np.errstate(invalid="ignore", divide="ignore"):
                X = (w[:, None] * np.nan_to_num(X) + w_new[:, None] * np.nan_to_num(X_new)) / total[:, None]
            w = total
        points, weights = np.full((len(cur.keypoints), 3), np.nan), np.zeros(len(cur.keypoints))
        known = w > 0
        points[i_cur[known]], weights[i_cur[known]] = X[known], w[known]
        track_ids = self._new_tracks(len(cur.keypoints))
        track_ids[i_cur] = ref.track_ids[i_ref]
        return points, weights, track_ids
