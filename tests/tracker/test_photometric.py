"""The photometric (MonoGS-style) tracker: pose recovery against a map built from ground truth, its
fallbacks, and a short run of the pipeline with it."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from giga.data.synthetic import SyntheticStreet
from giga.depth.ground_truth import GroundTruthDepth
from giga.eval.trajectory import evaluate_trajectory
from giga.geometry import inverse, is_finite_pose, make_pose, rotation_angle_deg, so3_exp
from giga.map.gaussians import GaussianMap
from giga.pipeline import Components, Pipeline
from giga.renderer.renderers import CpuRenderer
from giga.testing.contracts import keyframes_from
from giga.tracker.photometric import PhotometricTracker
from giga.tracker.photometric.pose_update import in_camera_frame, moved, updated_pose
from giga.types import Camera, DepthPrediction, TrackingContext

WIDTH, HEIGHT = 160, 48
#: 10 cm and 1 degree off: what a constant-velocity prediction typically misses by.
PERTURBATION = make_pose(so3_exp(np.deg2rad(1.0) * np.array([0.0, 1.0, 0.0])), np.array([0.06, 0.03, 0.08]))


@pytest.fixture(scope="module")
def single_thread():
    """Tiny renders: on a shared machine the OpenMP threads mostly wait for each other."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def frames():
    return list(SyntheticStreet(n_frames=40, width=WIDTH, height=HEIGHT, end=10))


@pytest.fixture(scope="module")
def gt_map(single_thread, frames):
    """(map, renderer) built from ground-truth poses and depth of frames 0, 2, 4, 6, 8."""
    keyframes = keyframes_from(frames[:9], step=2)
    map_, renderer = GaussianMap(render_width=WIDTH, pixel_subsample=3, iterations=30, device="cpu"), CpuRenderer()
    for i, kf in enumerate(keyframes):
        map_.insert(kf)
        map_.optimize(keyframes[max(0, i - 3):i + 1], renderer)
    return map_, renderer


def _context(map_, renderer, previous_pose, keyframe_pose=None, keyframe_index=None) -> TrackingContext:
    """The context the pipeline gives a tracker when a map and a renderer are configured."""
    return TrackingContext(previous_pose=previous_pose, keyframe_pose=keyframe_pose, keyframe_index=keyframe_index,
                           gaussians=lambda pose, K: map_.gaussians_for(Camera(pose, K)), rasterize=renderer.render)


def _error(estimate: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """(metres, degrees) between two poses."""
    e = inverse(truth) @ estimate
    return float(np.linalg.norm(e[:3, 3])), rotation_angle_deg(e[:3, :3])


def test_pose_update_moves_the_scene_as_the_pose_moves_the_camera(single_thread, gt_map, frames):
    """Rendering the moved Gaussians from the prediction = rendering the map from ``updated_pose``."""
    map_, renderer = gt_map
    prediction = frames[5].gt_pose
    K = frames[5].intrinsics
    phi, t = torch.tensor([0.01, -0.02, 0.005], dtype=torch.float64), torch.tensor([0.1, -0.05, 0.2],
                                                                                  dtype=torch.float64)
    g = map_.gaussians_for(Camera(prediction, K))
    moved_render = renderer.render(moved(in_camera_frame(g, prediction), phi, t), Camera(np.eye(4), K))
    direct = renderer.render(g, Camera(updated_pose(prediction, phi, t), K))
    # float32 rounding differs between the two frames, which can swap near-tied depth orders: a few pixels
    difference = (moved_render.color - direct.color).abs().amax(-1)
    assert float(difference.mean()) < 1e-3 and float((difference > 1e-2).float().mean()) < 0.01
    assert float((moved_render.alpha - direct.alpha).abs().mean()) < 1e-3


@pytest.mark.parametrize("index", [3, 5])  # non-keyframes: views the map was not fitted to
def test_recovers_a_perturbed_pose(gt_map, frames, index):
    map_, renderer = gt_map
    frame = frames[index]
    start = frame.gt_pose @ PERTURBATION
    tracker = PhotometricTracker(render_width=WIDTH, iterations=100, exposure=False)
    context = _context(map_, renderer, start, frames[index - 1].gt_pose, index - 1)
    result = tracker.track(frame, DepthPrediction(frame.gt_depth), context)
    metres, degrees = _error(result.pose, frame.gt_pose)
    assert _error(start, frame.gt_pose) == pytest.approx((0.104, 1.0), abs=2e-3)
    assert not result.tracking_lost and result.diagnostics["model"] == "photometric"
    assert result.diagnostics["loss"] < result.diagnostics["loss_initial"]
    # measured 3.8 / 2.7 cm and 0.23 / 0.16 degrees (frames 3 / 5): bounded by the map's fit at 160 x 48
    assert metres < 0.06 and degrees < 0.35, (metres, degrees)


def test_without_a_map_returns_the_constant_velocity_prediction_flagged(frames):
    tracker = PhotometricTracker(render_width=WIDTH)
    first = tracker.track(frames[0], None, TrackingContext())
    assert np.array_equal(first.pose, np.eye(4)) and first.is_keyframe and not first.tracking_lost
    assert first.landmarks is not None and np.all(first.landmarks[:, 2] > 0)  # monocular seeds for the map
    previous = make_pose(np.eye(3), np.array([0.0, 0.0, 1.0]))
    second = tracker.track(frames[1], None, TrackingContext(previous_pose=previous, keyframe_pose=np.eye(4),
                                                            keyframe_index=0))
    assert second.tracking_lost and np.array_equal(second.pose, previous)
    assert "map" in second.diagnostics["reason"]


def test_a_view_the_map_does_not_cover_is_lost_not_guessed(gt_map, frames):
    map_, renderer = gt_map
    facing_away = frames[5].gt_pose @ make_pose(so3_exp(np.array([0.0, np.pi, 0.0])), np.zeros(3))
    tracker = PhotometricTracker(render_width=WIDTH)
    result = tracker.track(frames[5], DepthPrediction(frames[5].gt_depth), _context(map_, renderer, facing_away))
    assert result.tracking_lost and is_finite_pose(result.pose)
    assert np.allclose(result.pose, facing_away)


def test_the_first_pose_can_be_the_datasets(frames):
    tracker = PhotometricTracker(first_pose="gt")
    assert np.allclose(tracker.track(frames[3], None, TrackingContext()).pose, frames[3].gt_pose)
    with pytest.raises(Exception, match="first_pose"):
        PhotometricTracker(first_pose="origin")


def test_pipeline_tracks_ten_frames_with_bounded_error(single_thread, frames):
    """tracker=photometric map=gaussians renderer=cpu depth=gt: frame 1 starts a metre off (no velocity yet)."""
    components = Components(tracker=PhotometricTracker(render_width=WIDTH), depth=GroundTruthDepth(),
                            map=GaussianMap(render_width=WIDTH, iterations=30, device="cpu"), renderer=CpuRenderer())
    result = Pipeline(components).run(frames)
    assert result.completed, result.error_traceback
    assert not any(r.tracking_lost for r in result.frames)
    metrics = evaluate_trajectory(result.poses(), result.gt_poses(), result.timestamps(), alignment="se3")
    # measured: ATE 8.7 cm, RPE 9 cm / 0.5 deg per one-metre step
    assert metrics["ate_rmse_m"] < 0.2, metrics
    assert 1 < len(result.keyframes) < len(frames)
    reasons = {r.diagnostics.get("keyframe_reason") for r in result.frames}
    assert "first" in reasons and reasons - {"first", None}
