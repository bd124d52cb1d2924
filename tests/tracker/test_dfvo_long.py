"""The DF-VO tracker over real drives of hundreds of frames and over hard sequences made from them.

KITTI 07 frames 0-159 (a slow start, speeds from 9 to 85 cm per frame, two turns) and KITTI 06
frames 0-50 with a stop, blank frames, dropped frames, an exposure jump and a reversal inserted
(``giga.testing.sequences``), all through the pipeline with ``depth=none``, SIFT features. The
figures and the DISK+LightGlue runs are in ``experiments/bench/bench_tracking_long.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from giga.data.kitti import KittiOdometry
from giga.geometry import inverse, make_pose, se3_exp, so3_exp, transform_points
from giga.testing import sequences
from giga.testing.tracking_runs import run_tracker
from giga.tracker.dfvo.bundle import bundle_adjust
from giga.tracker.dfvo.tracker import DFVOTracker
from giga.tracker.dfvo.window import KeyframeWindow, WindowSettings
from giga.tracker.features.opencv import SIFTFeatures

AT = 25


def sift_tracker(**overrides) -> DFVOTracker:
    return DFVOTracker(SIFTFeatures(contrast_threshold=0.04, resize_max=720), **overrides)


@pytest.fixture(scope="module")
def k06(kitti_root):
    return list(KittiOdometry(kitti_root, "06"))


@pytest.fixture(scope="module")
def k06_run(k06):
    return run_tracker(sift_tracker(), k06)


def check_healthy(run, max_lost: int = 0):
    assert run.all_finite()
    rotations = run.poses[:, :3, :3]
    assert np.abs(rotations.transpose(0, 2, 1) @ rotations - np.eye(3)).max() < 1e-9
    assert run.lost.sum() <= max_lost


# -- the window's solver -------------------------------------------------------------------------
K_KITTI = np.array([[707.0, 0, 601], [0, 707, 183], [0, 0, 1]])


def observed_scene(truth: np.ndarray, rng, focal: float = 1.0, noise_px: float = 0.2):
    """Points [P, 3], and the (camera, point, pixel) of each observation by cameras ``truth`` whose
    focal lengths are ``focal`` times K_KITTI's."""
    X = np.stack([rng.uniform(-15, 15, 600), rng.uniform(-3, 2, 600), rng.uniform(10, 45, 600)], axis=1)
    cam, pt, px = [], [], []
    for c, T in enumerate(truth):
        Xc = X @ T[:3, :3].T + T[:3, 3]
        uv = Xc[:, :2] / Xc[:, 2:] * 707 * focal + [601, 183]
        seen = np.flatnonzero((uv[:, 0] > 0) & (uv[:, 0] < 1226) & (uv[:, 1] > 0) & (uv[:, 1] < 370) & (Xc[:, 2] > 1))
        cam += [c] * len(seen)
        pt += list(seen)
        px.append(uv[seen] + rng.normal(0, noise_px, (len(seen), 2)))
    return X, np.array(cam), np.array(pt), np.concatenate(px)


def test_bundle_adjustment_recovers_perturbed_cameras_and_points():
    rng = np.random.default_rng(0)
    truth = np.stack([inverse(make_pose(so3_exp([0, 0.02 * i, 0]), [0.1 * i, 0, 1.0 * i])) for i in range(8)])
    X, cam, pt, px = observed_scene(truth, rng)
    px[:30] += 25.0  # mismatches
    start = truth.copy()
    for c in range(2, 8):
        start[c] = se3_exp(rng.normal(0, 0.01, 6)) @ truth[c]
    fixed = np.arange(8) < 2
    result = bundle_adjust(start, X + rng.normal(0, 0.2, X.shape), cam, pt, px, K_KITTI, fixed, iterations=15)

    def centre_error(T):
        return max(np.linalg.norm(inverse(T[c])[:3, 3] - inverse(truth[c])[:3, 3]) for c in range(8))
    assert result.cost_after < 0.1 * result.cost_before
    assert centre_error(result.cam_T_world) < 0.3 * centre_error(start)
    assert np.array_equal(result.cam_T_world[:2], start[:2])  # fixed cameras stay
    assert np.median(result.errors_px) < 0.3 and np.median(result.errors_px[:30]) > 10  # outliers stay out
    assert result.focal == 1.0  # not refined unless asked


def test_bundle_adjustment_finds_a_focal_length_off_by_three_percent_in_a_turn():
    """A turn (3 degrees a frame) seen by a camera whose true focal length is 0.97 of the calibration's."""
    rng = np.random.default_rng(1)
    truth = np.stack([inverse(make_pose(so3_exp([0, 0.05 * i, 0]), [0.2 * i, 0, 0.5 * i])) for i in range(8)])
    X, cam, pt, px = observed_scene(truth, rng, focal=0.97)
    fixed = np.arange(8) < 2
    start = truth.copy()
    start[2:] = [se3_exp(rng.normal(0, 0.005, 6)) @ T for T in truth[2:]]
    X0 = X + rng.normal(0, 0.1, X.shape)
    trusted = bundle_adjust(start, X0, cam, pt, px, K_KITTI, fixed, iterations=20)
    refined = bundle_adjust(start, X0, cam, pt, px, K_KITTI, fixed, iterations=20, focal_sigma=0.1)
    assert abs(refined.focal - 0.97) < 0.005, refined.focal
    assert refined.cost_after < 0.7 * trusted.cost_after

    def centre_error(T):
        return max(np.linalg.norm(inverse(T[c])[:3, 3] - inverse(truth[c])[:3, 3]) for c in range(8))
    # Trusted, the wrong focal length bends the turn: the cameras end further off than they started.
    assert centre_error(refined.cam_T_world) < 0.5 * centre_error(start) < 0.05 * centre_error(trusted.cam_T_world)
    held = bundle_adjust(start, X0, cam, pt, px, K_KITTI, fixed, iterations=20, focal_sigma=1e-4)
    assert abs(held.focal - 1.0) < 1e-3  # a tight prior keeps the calibration
    straight = np.stack([inverse(make_pose(np.eye(3), [0, 0, 1.0 * i])) for i in range(8)])
    X, cam, pt, px = observed_scene(straight, rng)
    still = bundle_adjust(straight, X, cam, pt, px, K_KITTI, fixed, iterations=20, focal_sigma=0.1)
    assert abs(still.focal - 1.0) < 0.01  # straight ahead, with the right calibration: no drift
    with pytest.raises(ValueError, match="window.focal_sigma must be >= 0"):
        WindowSettings(focal_sigma=-0.1)


def test_the_window_refuses_an_adjustment_that_contradicts_the_motion_and_stays_as_it_was():
    rng = np.random.default_rng(2)
    truth = np.stack([inverse(make_pose(np.eye(3), [0.0, 0, 1.0 * i])) for i in range(4)])  # cam_T_world
    X, cam, pt, px = observed_scene(truth, rng)

    def keyframe(c, odom_T_cam):
        seen = cam == c
        points = transform_points(truth[c], X[pt[seen]])
        return odom_T_cam, px[seen], pt[seen].astype(np.int64), points, K_KITTI

    window = KeyframeWindow(WindowSettings(size=4, fixed=2, iterations=10, focal_sigma=0))
    assert window.add(*keyframe(0, inverse(truth[0]))) is None and window.add(*keyframe(1, inverse(truth[1]))) is None
    wrong = make_pose(np.eye(3), [0.0, 0, 5.0])  # the tracker says 4 m from the last keyframe, the images 1 m
    refused = window.add(*keyframe(2, wrong))
    assert not refused.accepted and refused.shift > 2.0 and np.array_equal(refused.odom_T_cam, wrong)
    assert len(window._keyframes) == 2 and len(window._ids) == 0  # nothing of the refused adjustment stayed
    taken = window.add(*keyframe(2, make_pose(np.eye(3), [0.0, 0, 2.05])))
    assert taken.accepted and np.linalg.norm(taken.odom_T_cam[:3, 3] - [0, 0, 2.0]) < 0.02
    assert len(window._keyframes) == 3


# -- real drives ---------------------------------------------------------------------------------
@pytest.mark.slow
def test_kitti07_slow_start_and_turns_track_every_frame(kitti_root):
    """The 160 frames that used to end in a non-finite pose at frame 107."""
    tracker = sift_tracker()
    run = run_tracker(tracker, list(KittiOdometry(kitti_root, "07")))
    check_healthy(run)
    print(f"KITTI 07 0-159, SIFT, depth=none: ATE {run.ate():.3f} m, {run.predicted.sum()} predicted")
    assert run.predicted.sum() <= 3
    assert run.ate() < 0.25  # measured 0.19 (0.43 with the calibration's focal length trusted; docs/benchmarks.md)
    focal = [d["focal_scale"] for d in run.diagnostics if "focal_scale" in d]
    assert 0.95 < min(focal) and max(focal) < 1.03  # the window's focal length stays near the calibration's
    assert f"focal length x{focal[-1]:.3f} of the calibration's" in tracker.describe()  # in metrics.json


@pytest.mark.slow
def test_kitti06_monocular(k06_run):
    check_healthy(k06_run)
    assert k06_run.ate() <= 0.05


# -- hard sequences made from the real frames ----------------------------------------------------
@pytest.mark.slow
def test_a_stop_holds_the_pose_and_keeps_the_scale(k06, k06_run):
    run = run_tracker(sift_tracker(), sequences.with_stop(k06, AT, 30))
    check_healthy(run)
    stop = slice(AT, AT + 31)
    assert run.largest_move_m(stop) < 0.02
    assert {d["model"] for d in run.diagnostics[AT + 1:AT + 31]} == {"stationary"}
    assert abs(run.ate() - k06_run.ate()) < 0.02


@pytest.mark.slow
@pytest.mark.parametrize("white", [0, 3])
def test_blank_frames_are_lost_then_reacquired_with_the_scale(k06, k06_run, white):
    frames = sequences.with_blank(k06, AT, 6)
    if white:
        frames = sequences.with_blank(frames, AT + 6, white, value=255)
    inserted = range(AT, AT + 6 + white)
    run = run_tracker(sift_tracker(), frames)
    check_healthy(run, max_lost=len(inserted))
    assert run.lost[list(inserted)].all()
    assert run.reacquired_within(inserted.stop) <= 5
    assert run.ate_without(inserted) <= 0.06
    assert all(run.diagnostics[i].get("bridged") for i in inserted)  # re-placed once tracking returned


@pytest.mark.slow
def test_dropped_frames_are_a_real_jump_not_a_scale_error(k06):
    run = run_tracker(sift_tracker(), sequences.with_dropped(k06, AT, 3))
    check_healthy(run)
    assert run.predicted.sum() == 0
    assert run.ate() < 0.2


@pytest.mark.slow
@pytest.mark.parametrize("derive", [lambda f: sequences.with_exposure(f, AT, 1.6),
                                    lambda f: sequences.with_reversal(f, AT, 5)], ids=["exposure", "reversal"])
def test_exposure_jump_and_reversal(k06, derive):
    run = run_tracker(sift_tracker(), derive(k06))
    check_healthy(run)
    assert run.ate() < 0.07


@pytest.mark.slow
def test_walking_speed_at_30_frames_per_second():
    """A few centimetres a frame: most pairs have under a pixel of parallax, and the scale must hold."""
    from giga.data.synthetic import SyntheticStreet

    walk = sequences.renumber(list(SyntheticStreet(n_frames=3000, step_m=0.047, end=300)), 1 / 30)
    run = run_tracker(sift_tracker(), walk)
    check_healthy(run)
    percent = 100 * run.ate() / run.path_m()
    print(f"walk: ATE {percent:.2f} % of the {run.path_m():.1f} m path, {run.predicted.sum()} predicted")
    assert run.predicted.sum() <= 10
    # measured 0.30 (0.71 without the smoother of the frames between window keyframes)
    assert percent < 0.5


def test_derived_sequences_follow_the_images():
    from giga.testing.contracts import synthetic_frames

    frames = list(synthetic_frames(6))
    stop = sequences.with_stop(frames, 2, 3)
    assert len(stop) == 9 and [f.index for f in stop] == list(range(9))
    assert all(np.array_equal(f.gt_pose, frames[2].gt_pose) for f in stop[2:6])
    assert not np.array_equal(stop[3].image, frames[2].image)  # fresh sensor noise
    blank = sequences.with_blank(frames, 3, 2)
    assert blank[3].image.max() == 0 and np.array_equal(blank[3].gt_pose, frames[2].gt_pose)
    back = sequences.with_reversal(frames, 3, 2)
    order = (0, 1, 2, 3, 2, 1, 2, 3, 4, 5)
    assert all(np.array_equal(f.gt_pose, frames[i].gt_pose) for f, i in zip(back, order, strict=True))
    assert len(sequences.with_dropped(frames, 2, 2)) == 4
