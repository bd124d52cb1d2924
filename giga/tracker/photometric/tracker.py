"""Tracker ``photometric``: each frame's pose optimised against the rendered map, as MonoGS tracks.

Per frame: predict by constant velocity (the last frame-to-frame motion, kept relative so that
loop corrections of ``context.previous_pose`` carry over), express the map's Gaussians seen from
the prediction in its camera frame once, then run Adam on a small update ``(phi, t)`` applied to
those Gaussians (``pose_update``), rendering through ``context.rasterize`` so the renderer's
gradients w.r.t. means and quaternions give the pose gradient. The loss is MonoGS's (``loss``),
optionally with an affine exposure. The lowest-loss pose wins; the loop stops early when the loss
stops improving.

No map to track against (the first frame, an empty map, no renderer): the first frame takes the
configured ``first_pose``, later ones the prediction, flagged ``tracking_lost``. Too little of the
view covered by the map, or a non-finite loss, also returns the prediction, flagged.

The figures of each frame (frames.jsonl's tracker columns) are ``PhotometricDiagnostics``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch

from giga.checkpoint import Stateful
from giga.errors import ConfigError
from giga.geometry import inverse, is_finite_pose
from giga.interfaces import Tracker
from giga.map.views import render_intrinsics
from giga.renderer.renderers import expected_depth
from giga.settings import settings
from giga.tracker.outcome import Lost
from giga.tracker.photometric.diagnostics import PhotometricDiagnostics
from giga.tracker.photometric.keyframes import OverlapGate
from giga.tracker.photometric.landmarks import LandmarkSeeding, seed_landmarks
from giga.tracker.photometric.loss import Target, covered, make_target, tracking_loss
from giga.tracker.photometric.pose_update import in_camera_frame, moved, updated_pose
from giga.types import Camera, DepthPrediction, Frame, Intrinsics, RenderOutput, TrackingContext, TrackResult

FIRST_POSES = ("identity", "gt")


@dataclass(frozen=True)
class PoseLearningRates:
    """Adam's step sizes for the pose and the exposure (``tracker.lr``)."""

    rotation: float = 0.003  # radians per step (MonoGS cam_rot_delta)
    translation: float = 0.01  # tracker units (m with a metric depth model) per step
    exposure: float = 0.01  # for the affine brightness exp(a) * colour + b (with exposure: true)


class PhotometricTracker(Tracker, Stateful):
    """MonoGS-style direct tracking on the map's renders (needs a map and a renderer)."""

    STATE = ("_velocity", "rng")

    def __init__(
        self,
        # pixels the view is rendered and compared at (height in proportion; narrower frames are not upsampled)
        render_width: int = 160,
        iterations: int = 100,  # Adam steps per frame at most (MonoGS: 100; 0: the prediction is only scored)
        lr: PoseLearningRates = PoseLearningRates(),  # Adam's step sizes
        exposure: bool = True,  # optimise an affine brightness exp(a) * colour + b with the pose
        min_alpha: float = 0.5,  # pixels count where the render is at least this opaque
        # colour pixels count where the image gradient (Sobel / 8, in [0, 1]) reaches this (0: every covered pixel)
        min_gradient: float = 0.01,
        # loss = (1 - w) L1 colour + w L1 depth, where the frame has depth (MonoGS alpha 0.95; 0: colour only)
        depth_weight: float = 0.05,
        patience: int = 20,  # stop when the loss has not improved for this many steps
        min_improvement: float = 1e-4,  # relative loss decrease that counts as an improvement
        min_coverage: float = 0.1,  # less of the view covered by the map: the frame is lost (prediction returned)
        first_pose: str = "identity",  # identity | gt (the dataset's pose of the first frame, when it has one)
        keyframes: OverlapGate = OverlapGate(),  # MonoGS's keyframe rule: scene-relative motion and map coverage
        landmarks: LandmarkSeeding = LandmarkSeeding(),  # depth=none: the points a new keyframe gives the map
        seed: int = 0,  # seeds the noise on the seeded landmarks' depths
    ):
        if render_width < 16 or iterations < 0 or patience < 1:
            raise ConfigError(f"tracker: render_width >= 16, iterations >= 0 and patience >= 1 are required, got "
                              f"{render_width}, {iterations}, {patience}")
        if first_pose not in FIRST_POSES:
            raise ConfigError(f"tracker.first_pose must be one of {FIRST_POSES}, got {first_pose!r}")
        if not (0 < min_alpha <= 1 and 0 <= depth_weight <= 1 and 0 <= min_coverage <= 1):
            raise ConfigError("tracker: 0 < min_alpha <= 1, 0 <= depth_weight <= 1 and 0 <= min_coverage <= 1 are "
                              f"required, got {min_alpha}, {depth_weight}, {min_coverage}")
        self.render_width, self.iterations = int(render_width), int(iterations)
        self.lr = settings(PoseLearningRates, lr, "tracker.lr")
        self.exposure, self.min_alpha, self.min_gradient = bool(exposure), float(min_alpha), float(min_gradient)
        self.depth_weight, self.patience, self.min_improvement = float(depth_weight), int(patience), min_improvement
        self.min_coverage, self.first_pose = float(min_coverage), first_pose
        self.gate = settings(OverlapGate, keyframes, "tracker.keyframes")
        self.landmarks = settings(LandmarkSeeding, landmarks, "tracker.landmarks")
        self.rng = np.random.default_rng(seed)
        self._velocity = np.eye(4)  # prev_T_cur of the last tracked frame

    # -- per frame ---------------------------------------------------------------------------
    def track(self, frame: Frame, depth: DepthPrediction | None, context: TrackingContext) -> TrackResult:
        start = time.perf_counter()
        K = render_intrinsics(frame.intrinsics, self.render_width)
        if context.previous_pose is None:  # a new sequence
            self._velocity = np.eye(4)
            pose = frame.gt_pose if self.first_pose == "gt" and frame.gt_pose is not None else np.eye(4)
            return self._result(frame, depth, context, np.asarray(pose, np.float64), None, K,
                                PhotometricDiagnostics(model="init"), start)
        previous = np.asarray(context.previous_pose, np.float64)
        prediction = previous @ self._velocity
        if context.gaussians is None or context.rasterize is None:
            return self._lost(prediction, "no map and renderer to track against (set map= and renderer=)", start)
        g = context.gaussians(prediction, K)
        if len(g) == 0:
            return self._lost(prediction, "the map is empty", start)
        found = self._optimise(in_camera_frame(g, prediction), prediction, make_target(frame, depth, K,
                                                                                        self.min_gradient), K, context)
        if isinstance(found, Lost):
            return self._lost(prediction, found.reason, start)
        pose, out, diag = found
        self._velocity = inverse(previous) @ pose
        return self._result(frame, depth, context, pose, out, K, diag, start)

    # -- the optimisation --------------------------------------------------------------------
    def _optimise(self, g_cam, prediction: np.ndarray, target: Target, K: Intrinsics,
                  context: TrackingContext) -> tuple[np.ndarray, RenderOutput, PhotometricDiagnostics] | Lost:
        """(pose, render at that pose, diagnostics), or why the frame cannot be tracked."""
        camera = Camera(np.eye(4), K)  # the Gaussians are in the predicted camera's frame
        phi = torch.zeros(3, dtype=torch.float64, requires_grad=True)
        t = torch.zeros(3, dtype=torch.float64, requires_grad=True)
        groups = [{"params": [phi], "lr": self.lr.rotation}, {"params": [t], "lr": self.lr.translation}]
        exposure = None
        if self.exposure:
            exposure = torch.zeros(2, requires_grad=True)
            groups.append({"params": [exposure], "lr": self.lr.exposure})
        optimiser = torch.optim.Adam(groups)
        best = (np.inf, None, None)  # (loss, (phi, t), render)
        initial, stale, steps = None, 0, 0
        for steps in range(1, self.iterations + 2):  # the last pass only scores the last step
            out = context.rasterize(moved(g_cam, phi, t), camera)
            if initial is None:
                coverage = float(covered(out, self.min_alpha).float().mean())
                if coverage < self.min_coverage:
                    return Lost(f"the map covers {coverage:.0%} of the view (min_coverage {self.min_coverage:.0%})")
            loss = tracking_loss(out, target, exposure, self.min_alpha, self.depth_weight)
            value = float(loss.detach())
            if not np.isfinite(value):
                break
            initial = value if initial is None else initial
            if value < best[0] * (1.0 - self.min_improvement):
                best, stale = (value, (phi.detach().clone(), t.detach().clone()), out), 0
            else:
                stale += 1
            if stale >= self.patience or steps > self.iterations:
                break
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
        if best[1] is None:
            return Lost("the tracking loss is not finite")
        pose = updated_pose(prediction, *best[1])
        if not is_finite_pose(pose):
            return Lost("the optimised pose is not finite")
        return pose, best[2], PhotometricDiagnostics("photometric", iterations=steps - 1, loss_initial=initial,
                                                     loss=best[0])

    # -- results -----------------------------------------------------------------------------
    def _result(self, frame, depth, context, pose, out, K, diag: PhotometricDiagnostics, start) -> TrackResult:
        overlap, median = 0.0, float("nan")
        if out is not None:
            with torch.no_grad():
                overlap = float(covered(out, self.min_alpha).float().mean())
                d = expected_depth(out, self.min_alpha)
                median = float(d[d > 0].median()) if bool((d > 0).any()) else median
        if not np.isfinite(median) and depth is not None and depth.valid_mask().any():
            median = float(np.median(depth.depth[depth.valid_mask()]))
        since = frame.index - context.keyframe_index if context.keyframe_index is not None else 0
        reason = self.gate.reason(overlap, pose, context.keyframe_pose, median, since)
        landmarks = None
        if reason is not None and depth is None:  # the map's only source of new points
            landmarks = seed_landmarks(out, K, self.landmarks, self.min_alpha, self.rng)
        diag.overlap, diag.median_depth = overlap, median if np.isfinite(median) else None
        diag.keyframe_reason, diag.ms = reason, 1000.0 * (time.perf_counter() - start)
        return TrackResult(pose=pose, is_keyframe=reason is not None, landmarks=landmarks, diagnostics=diag.as_row())

    def _lost(self, prediction: np.ndarray, reason: str, start: float) -> TrackResult:
        diag = PhotometricDiagnostics("lost", reason, predicted=True, ms=1000.0 * (time.perf_counter() - start))
        return TrackResult(pose=prediction, is_keyframe=False, tracking_lost=True, diagnostics=diag.as_row())
