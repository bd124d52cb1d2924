"""Tracker ``dfvo``: GigaSLAM's DF-VO-style front end on sparse feature matches.

Per frame: extract features once (they serve as the reference of the next step), match them
against the reference view (the last successfully tracked frame), then

1. near-zero image motion -> "stationary": identity motion, and the reference is kept so that
   parallax can build up;
2. essential matrix vs homography by GRIC (``two_view``): a valid E gives the rotation and the
   direction of travel, whose length comes from ``scale`` -- the depth model's depth when there
   is one, else the tracker's own triangulated structure;
3. when H wins, E fails cheirality or the scale fit fails: PnP against points of known depth in
   the reference (``pnp``: the depth map, else the structure); failing that, a valid E keeps the
   last speed, and a winning H is read as a rotation on the spot;
4. nothing fits -> "lost": a constant-velocity prediction, flagged, and the reference is kept so
   that the next good frame is matched against the last good one.

Diagnostics per frame: n_keypoints, n_matches, n_inliers, model ("init" | "E" | "H" | "PnP" |
"stationary" | "lost"), scale, flow_px, keyframe, tracking_lost, gric_e / gric_h, reason (lost), ms.

Monocular scale (``depth=None``): the first pair sets the unit, its translation having norm 1 per
frame (KITTI's 10 Hz, about a metre per unit). Each pair triangulates its matches in that unit;
the points ride along with their keypoints (fused with later triangulations, weighted by parallax)
and the next pair's unit translation is scaled so that the points it re-triangulates keep their
depths. The structure survives rotations and stationary spells; after a reset (a long loss) the
last speed sets the unit again. Noisy matches (DISK's pixel-grid keypoints, ORB) are refined to
sub-pixel by Lucas-Kanade first (``refine``), or their noise would become scale drift.

Poses: the relative motion is composed onto ``context.previous_pose`` (corrected by the
orchestrator after loop closures), so the tracker keeps no world pose of its own.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cv2
import numpy as np

from giga.geometry import inverse, is_finite_pose, make_pose, se3_exp, se3_log, transform_points
from giga.interfaces import Tracker
from giga.tracking.dfvo.flow_gate import FlowGate
from giga.tracking.dfvo.pnp import backproject, solve_pnp
from giga.tracking.dfvo.refine import refine_matches
from giga.tracking.dfvo.scale import depth_at, fit_scale
from giga.tracking.dfvo.two_view import ESTIMATORS, epipolar_inliers, estimate_two_view, match_noise_px, triangulate
from giga.tracking.features.base import FeatureBackend, Features, to_gray
from giga.tracking.keyframes import MotionGate
from giga.types import DepthPrediction, Frame, TrackingContext, TrackResult


@dataclass
class _View:
    """One tracked image and what later steps reuse of it."""

    features: Features  # as extracted (the backend reports keypoints in frame pixels)
    keypoints: np.ndarray  # [N, 2] float64
    gray: np.ndarray  # [H, W] uint8, for the flow gate
    depth: np.ndarray | None  # [H, W] prior depth, 0 = invalid; None without a depth model
    K: np.ndarray  # [3, 3]
    points: np.ndarray  # [N, 3] structure in this camera's frame (tracker units), nan = unknown
    weights: np.ndarray  # [N] confidence of each point: summed squared parallax (rad^2), 0 = unknown


@dataclass(frozen=True)
class _Motion:
    ref_T_cur: np.ndarray  # [4, 4]
    model: str  # "E" | "H" | "PnP" | "stationary"
    n_inliers: int
    scale: float | None  # length given to the unit E translation
    structure: tuple[np.ndarray, np.ndarray] | None  # (points, weights) of the current view; None: keep the ref


class DFVOTracker(Tracker):
    """Feature-based DF-VO: E/H by GRIC, depth-fitted scale, PnP fallback, flow keyframe gate.

    ``features`` is the feature backend (the ``tracker/features`` config group). Defaults are the
    authors' tracking settings (see the config ``conf/tracker/dfvo.yaml``).
    """

    def __init__(
        self,
        features: FeatureBackend,
        min_matches: int = 30,
        min_inliers: int = 20,
        stationary_flow_px: float = 0.5,
        estimator: str = "usac",
        e_threshold_px: float = 0.2,
        e_prob: float = 0.999,
        h_threshold_px: float = 1.0,
        gric_sigma_px: float = 0.8,
        gric_adaptive_sigma: str = "monocular",
        min_cheirality_ratio: float = 0.1,
        min_parallax_deg: float = 1.0,
        structure_threshold_px: float = 1.0,
        max_match_depth_m: float = 65.0,
        scale_min_row: float = 0.3,
        scale_min_depth_m: float = 0.0,
        scale_max_depth_m: float = 100.0,
        scale_min_points: int = 10,
        scale_threshold: float = 0.1,
        pnp_threshold_px: float = 1.0,
        pnp_iterations: int = 100,
        pnp_max_depth_m: float = 50.0,
        keyframe_flow_px: float = 24.0,
        keyframe_min_translation: float = 0.0,
        keyframe_min_rotation_deg: float = 0.0,
        keyframe_max_interval: int = 0,
        max_lost_frames: int = 10,
        refine_noise_px: float = 0.3,
    ):
        if not isinstance(features, FeatureBackend):
            raise TypeError(f"features must be a FeatureBackend, got {type(features).__name__}")
        if gric_adaptive_sigma not in ("never", "monocular", "always"):
            raise ValueError(f"gric_adaptive_sigma must be never, monocular or always, got {gric_adaptive_sigma!r}")
        if estimator not in ESTIMATORS:
            raise ValueError(f"estimator must be one of {sorted(ESTIMATORS)}, got {estimator!r}")
        if min_matches < 8 or min_inliers < 5:
            raise ValueError("min_matches must be >= 8 and min_inliers >= 5")
        self.features = features
        self.min_matches, self.min_inliers, self.stationary_flow_px = min_matches, min_inliers, stationary_flow_px
        self.two_view = dict(estimator=estimator, e_threshold_px=e_threshold_px, prob=e_prob,
                             h_threshold_px=h_threshold_px, sigma_px=gric_sigma_px,
                             min_cheirality_ratio=min_cheirality_ratio)
        self.gric_adaptive_sigma = gric_adaptive_sigma
        self.min_parallax_deg, self.max_match_depth_m = min_parallax_deg, max_match_depth_m
        self.structure_threshold_px = structure_threshold_px
        self.scale_min_row, self.scale_depth_range = scale_min_row, (scale_min_depth_m, scale_max_depth_m)
        self.scale_min_points, self.scale_threshold = scale_min_points, scale_threshold
        self.pnp = dict(threshold_px=pnp_threshold_px, iterations=pnp_iterations, min_inliers=min_inliers)
        self.pnp_max_depth_m = pnp_max_depth_m
        motion = MotionGate(keyframe_min_translation, keyframe_min_rotation_deg, keyframe_max_interval)
        uses_motion = keyframe_min_translation > 0 or keyframe_min_rotation_deg > 0 or keyframe_max_interval > 0
        self.gate = FlowGate(keyframe_flow_px, motion if uses_motion else None)
        self.max_lost_frames, self.refine_noise_px = max_lost_frames, refine_noise_px
        self._reset()

    def _reset(self) -> None:
        self._ref: _View | None = None  # the last well-tracked view
        self._ref_T_prev = np.eye(4)  # where the previous frame is relative to the reference
        self._since_ref = 0  # frames since the reference
        self._velocity = np.eye(4)  # prev_T_cur per frame, for predictions
        self._speed = 1.0  # last translation per frame (tracker units): the unit after a reset
        self._lost = 0  # consecutive lost frames
        self._refine: bool | None = None  # LK-refine matches? Decided on the first pair by their noise

    # -- per frame ---------------------------------------------------------------------------
    def track(self, frame: Frame, depth: DepthPrediction | None, context: TrackingContext) -> TrackResult:
        start = time.perf_counter()
        if context.previous_pose is None:  # a new sequence
            self._reset()
        previous = np.eye(4) if context.previous_pose is None else np.asarray(context.previous_pose, np.float64)
        view = self._observe(frame, depth)
        diag = {"n_keypoints": len(view.keypoints), "n_matches": 0, "n_inliers": 0, "scale": None, "flow_px": None}

        if self._ref is None:
            if len(view.keypoints) < self.min_matches:
                return self._lost_result(previous, view, diag, "too few keypoints to start", start)
            self._start(view)
            self.gate.reset(view.gray, view.keypoints, view.features.scores)
            return self._result(previous, True, view.points, {**diag, "model": "init"}, start)

        self._since_ref += 1
        motion = self._estimate(self._ref, view, diag)
        if isinstance(motion, str):
            return self._lost_result(previous, view, diag, motion, start)

        pose = previous @ inverse(self._ref_T_prev) @ motion.ref_T_cur
        if not is_finite_pose(pose):
            return self._lost_result(previous, view, diag, "non-finite motion", start)
        self._velocity = np.eye(4) if motion.model == "stationary" else se3_exp(
            se3_log(motion.ref_T_cur) / self._since_ref)
        self._lost = 0
        speed = np.linalg.norm(self._velocity[:3, 3])
        self._speed = speed if speed > 0 else self._speed
        if motion.structure is None:  # stationary: keep the reference, let parallax build up
            self._ref_T_prev = motion.ref_T_cur
            landmarks = self._ref.points
        else:
            view.points, view.weights = motion.structure
            self._ref, self._ref_T_prev, self._since_ref = view, np.eye(4), 0
            landmarks = view.points

        flow = self.gate.flow_px(view.gray)
        since = frame.index - context.keyframe_index if context.keyframe_index is not None else 0
        is_keyframe = self.gate.is_keyframe(flow, pose, context.keyframe_pose, since)
        if is_keyframe:
            self.gate.reset(view.gray, view.keypoints, view.features.scores)
        diag.update(model=motion.model, n_inliers=motion.n_inliers, scale=motion.scale,
                    flow_px=flow if np.isfinite(flow) else None)
        return self._result(pose, is_keyframe, landmarks, diag, start)

    def _start(self, view: _View) -> None:
        self._ref, self._ref_T_prev, self._since_ref = view, np.eye(4), 0

    def _lost_result(self, previous: np.ndarray, view: _View, diag: dict, reason: str, start: float) -> TrackResult:
        """Constant-velocity prediction; the reference stays unless the loss has lasted too long."""
        pose = previous @ self._velocity
        self._ref_T_prev = self._ref_T_prev @ self._velocity
        self._lost += 1
        if self._ref is not None and self._lost >= self.max_lost_frames and len(view.keypoints) >= self.min_matches:
            self._start(view)  # re-initialise here (the last speed sets the monocular unit); keyframe gate unchanged
        diag.update(model="lost", reason=reason)
        return self._result(pose, False, None, diag, start, lost=True)

    def _result(self, pose, is_keyframe, points, diag, start, lost=False) -> TrackResult:
        landmarks = None if points is None else points[np.isfinite(points[:, 0])].astype(np.float32)
        diag.update(keyframe=bool(is_keyframe), tracking_lost=lost, ms=1000.0 * (time.perf_counter() - start))
        return TrackResult(pose=np.asarray(pose, np.float64), is_keyframe=is_keyframe, tracking_lost=lost,
                           landmarks=landmarks, diagnostics=diag)

    # -- one view ----------------------------------------------------------------------------
    def _observe(self, frame: Frame, depth: DepthPrediction | None) -> _View:
        features = self.features.extract(frame.image)
        prior = None
        if depth is not None:
            prior = np.where(depth.valid_mask(), depth.depth, 0.0).astype(np.float32)
            if prior.shape != (frame.height, frame.width):
                prior = cv2.resize(prior, (frame.width, frame.height), interpolation=cv2.INTER_NEAREST)
        keypoints = np.asarray(features.keypoints, np.float64).reshape(-1, 2)
        points, weights = np.full((len(keypoints), 3), np.nan), np.zeros(len(keypoints))
        return _View(features, keypoints, to_gray(frame.image), prior, frame.intrinsics.K, points, weights)

    # -- one pair ----------------------------------------------------------------------------
    def _estimate(self, ref: _View, cur: _View, diag: dict) -> _Motion | str:
        """The motion ref -> cur, or why there is none."""
        matches = self.features.match(ref.features, cur.features)  # [M, 2]
        if cur.depth is not None and self.max_match_depth_m > 0 and len(matches):
            matches = matches[depth_at(cur.depth, cur.keypoints[matches[:, 1]]) < self.max_match_depth_m]
        diag["n_matches"] = len(matches)
        if len(matches) < self.min_matches:
            return "too few matches"
        K = cur.K
        p_ref, p_cur = ref.keypoints[matches[:, 0]], cur.keypoints[matches[:, 1]]
        if self._refine is None:  # decided once per sequence, so that tracks stay consistent
            noise = match_noise_px(p_ref, p_cur, K)
            self._refine = bool(noise > self.refine_noise_px) if np.isfinite(noise) else None
            diag["match_noise_px"] = noise if np.isfinite(noise) else None
        if self._refine:
            p_cur = cur.keypoints[matches[:, 1]] = refine_matches(ref.gray, cur.gray, p_ref, p_cur)
        if np.median(np.linalg.norm(p_cur - p_ref, axis=1)) < self.stationary_flow_px:
            return _Motion(np.eye(4), "stationary", len(matches), None, None)

        monocular = ref.depth is None and cur.depth is None
        adaptive = self.gric_adaptive_sigma == "always" or (self.gric_adaptive_sigma == "monocular" and monocular)
        tv = estimate_two_view(p_ref, p_cur, K, adaptive_sigma=adaptive, **self.two_view)
        if tv is not None:
            diag.update(gric_e=tv.gric_e, gric_h=tv.gric_h, n_model_inliers=int(tv.inliers.sum()))
        e_valid = tv is not None and tv.model == "E" and tv.inliers.sum() >= self.min_inliers
        if e_valid:
            inl = np.flatnonzero(epipolar_inliers(p_ref, p_cur, K, tv.ref_T_cur, self.structure_threshold_px))
            X_unit, parallax = triangulate(p_ref[inl], p_cur[inl], K, tv.ref_T_cur, self.min_parallax_deg)
            scale = self._scale(ref, cur, matches[inl], X_unit, tv.ref_T_cur)
            if scale is not None:
                return self._e_motion(ref, cur, matches, inl, tv, X_unit, parallax, scale)

        pnp = self._pnp(ref, matches, p_cur, K)
        if pnp is not None:
            T, inliers = pnp
            inl = np.flatnonzero(epipolar_inliers(p_ref, p_cur, K, T, self.structure_threshold_px) | inliers)
            X, parallax = triangulate(p_ref[inl], p_cur[inl], K, T, self.min_parallax_deg)
            return _Motion(T, "PnP", int(inliers.sum()), None, self._structure(ref, cur, matches, inl, T, X, parallax))
        if e_valid:  # direction measured, length not: keep the last speed
            diag["scale_from"] = "speed"
            return self._e_motion(ref, cur, matches, inl, tv, X_unit, parallax, self._speed * self._since_ref)
        if tv is not None and tv.model == "H" and tv.inliers.sum() >= self.min_inliers:
            T = make_pose(tv.R, np.zeros(3))  # turning on the spot, as far as anything here can tell
            inl = np.flatnonzero(tv.inliers)
            return _Motion(T, "H", len(inl), None, self._structure(ref, cur, matches, inl, T))
        return "E failed cheirality" if tv is not None and tv.model == "fail" else "no motion model fits the matches"

    def _e_motion(self, ref, cur, matches, inl, tv, X_unit, parallax, scale) -> _Motion:
        T = make_pose(tv.R, tv.t * scale)
        structure = self._structure(ref, cur, matches, inl, T, X_unit * scale, parallax)
        return _Motion(T, "E", int(tv.inliers.sum()), scale, structure)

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
                lo, hi = self.scale_depth_range
                keep = (pts[:, 1] >= self.scale_min_row * view.depth.shape[0]) & (d > lo) & (d <= hi)
                tri.append(X[keep, 2])
                prior.append(d[keep])
            fit = fit_scale(np.concatenate(tri), np.concatenate(prior), self.scale_threshold, self.scale_min_points)
            return None if fit is None else fit.scale
        known = ref.points[matches[:, 0], 2]  # [M] depths of the reference's structure
        if not np.isfinite(known).any():  # nothing to inherit: the unit (or the last speed) sets the scale
            return self._speed * self._since_ref
        fit = fit_scale(X_unit[:, 2], known, self.scale_threshold, self.scale_min_points)
        return None if fit is None else fit.scale

    def _pnp(self, ref: _View, matches: np.ndarray, p_cur: np.ndarray, K: np.ndarray):
        """PnP against the reference's prior depth (<= pnp_max_depth_m), else its structure."""
        if ref.depth is not None:
            p_ref = ref.keypoints[matches[:, 0]]
            d = depth_at(ref.depth, p_ref)
            ok = (d > 0) & (d <= self.pnp_max_depth_m)
            points = backproject(p_ref[ok], d[ok], K)
        else:
            points = ref.points[matches[:, 0]]
            ok = np.isfinite(points[:, 0])
            points = points[ok]
        found = solve_pnp(points, p_cur[ok], K, **self.pnp)
        if found is None:
            return None
        inliers = np.zeros(len(matches), dtype=bool)
        inliers[np.flatnonzero(ok)[found[1]]] = True
        return found[0], inliers

    def _structure(self, ref: _View, cur: _View, matches: np.ndarray, inl: np.ndarray, ref_T_cur: np.ndarray,
                   X_ref: np.ndarray | None = None, parallax: np.ndarray | None = None):
        """(points [N_cur, 3], weights [N_cur]) of the current view.

        Each inlier match carries its reference point over, fused with its new triangulation
        ``X_ref`` (ref frame) in proportion to their squared parallax: a point's depth improves as
        the camera passes it, and points that live long anchor the monocular scale.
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
        return points, weights
