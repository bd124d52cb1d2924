"""The fixed-lag smoother of the frames between window keyframes (``giga.tracker.dfvo.smoother``)."""

from __future__ import annotations

import numpy as np
import pytest

from giga.geometry import make_pose, so3_exp
from giga.tracker.dfvo.smoother import FrameSmoother
from giga.tracker.dfvo.window import WindowSettings

K = np.array([[500.0, 0, 320], [0, 500, 120], [0, 0, 1]])


def walk(n: int, step: float = 0.05) -> np.ndarray:
    """[n, 4, 4] odom_T_cam along a gentle left curve, looking ahead (z forward)."""
    poses = []
    for i in range(n):
        yaw = 0.002 * i
        poses.append(make_pose(so3_exp(np.array([0.0, yaw, 0.0])), [step * i * np.sin(yaw), 0.0, step * i]))
    return np.stack(poses)


def street(rng, n_points: int = 800) -> tuple[np.ndarray, np.ndarray]:
    """(track ids [P] sorted, points [P, 3]): facades on both sides, mostly far ahead."""
    x = rng.choice([-6.0, 6.0], n_points) + rng.normal(0, 0.5, n_points)
    X = np.stack([x, rng.uniform(-2, 3, n_points), rng.uniform(5, 60, n_points)], axis=1)
    return np.arange(n_points, dtype=np.int64), X


def seen(T: np.ndarray, ids: np.ndarray, X: np.ndarray, rng, noise_px: float = 0.3):
    """(pixels [M, 2], track ids [M]) of the points in front of camera ``T``, with pixel noise."""
    Xc = (X - T[:3, 3]) @ T[:3, :3]
    front = Xc[:, 2] > 1
    uv = Xc[front, :2] / Xc[front, 2:] * K[0, 0] + K[:2, 2]
    inside = (uv[:, 0] > 0) & (uv[:, 0] < 640) & (uv[:, 1] > 0) & (uv[:, 1] < 240)
    return uv[inside] + rng.normal(0, noise_px, (int(inside.sum()), 2)), ids[front][inside]


def along_axis_error(truth: np.ndarray, rng, sigma: float) -> np.ndarray:
    """The poses moved along their optical axis by noise of ``sigma`` (m): what PnP on far points gives."""
    noisy = truth.copy()
    noisy[:, :3, 3] += truth[:, :3, 2] * rng.normal(0, sigma, len(truth))[:, None]
    return noisy


def smoother() -> FrameSmoother:
    return WindowSettings().smoother()


def test_frames_between_keyframes_are_pulled_back_onto_the_path():
    rng = np.random.default_rng(0)
    truth = walk(41)
    ids, X = street(rng)
    estimate = along_axis_error(truth, rng, 0.05)
    estimate[[0, 40]] = truth[[0, 40]]
    s = smoother()
    for i, T in enumerate(estimate):
        s.add(i, T, *seen(truth[i], ids, X, rng))
    revised = s.smooth({0: truth[0], 40: truth[40]}, ids, X, K)
    assert sorted(revised) == list(range(1, 40))
    before = np.linalg.norm(estimate[1:40, :3, 3] - truth[1:40, :3, 3], axis=1)
    after = np.linalg.norm(np.stack([revised[i][:3, 3] for i in range(1, 40)]) - truth[1:40, :3, 3], axis=1)
    assert np.sqrt(np.mean(after**2)) < 0.25 * np.sqrt(np.mean(before**2))
    rotation_error = [np.linalg.norm(revised[i][:3, :3] - truth[i][:3, :3]) for i in range(1, 40)]
    assert max(rotation_error) < 2e-3
    for T in revised.values():  # rigid poses
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)


def test_real_sway_the_points_see_is_kept():
    """A walker's sway (5 cm sideways, ten frames a period) is motion the points see clearly: the
    prior must not flatten it, and a start without it must find it."""
    rng = np.random.default_rng(1)
    truth = walk(31)
    sway = 0.05 * np.sin(2 * np.pi * np.arange(31) / 10)
    estimate = truth.copy()
    truth[:, :3, 3] += truth[:, :3, 0] * sway[:, None]
    ids, X = street(rng)

    def error(observed: bool) -> float:
        s = smoother()
        for i, T in enumerate(estimate):
            s.add(i, T, *(seen(truth[i], ids, X, rng) if observed else (np.zeros((0, 2)), np.zeros(0, np.int64))))
        revised = s.smooth({0: truth[0], 30: truth[30]}, ids, X, K)
        return max(np.linalg.norm(revised[i][:3, 3] - truth[i][:3, 3]) for i in range(1, 30))

    assert error(observed=True) < 0.01
    assert error(observed=False) > 0.04  # the prior alone leaves the sway out


def test_lost_frames_follow_the_prior_and_anchors_hold():
    """Frames with no observations (lost) land on constant velocity between the anchors; a stop
    (stationary anchors) keeps its frames at one place, and the frames of the keyframes' corrections
    are spread along the path, not by frame count."""
    rng = np.random.default_rng(2)
    moving = walk(11)
    # ten frames standing still in the middle, then the same motion again
    truth = np.concatenate([moving, np.repeat(moving[-1:], 10, axis=0), moving[-1] @ moving[1:]])
    ids, X = street(rng)
    s = smoother()
    stop = range(11, 21)
    for i, T in enumerate(truth):
        lost = 3 <= i <= 7
        pixels, tracks = (np.zeros((0, 2)), np.zeros(0, np.int64)) if lost else seen(T, ids, X, rng)
        s.add(i, T, pixels, tracks, anchor=i in stop)
    shifted = truth[-1].copy()
    shifted[:3, 3] += [0.02, 0.0, 0.0]  # the window moved the newest keyframe by 2 cm
    revised = s.smooth({0: truth[0], len(truth) - 1: shifted}, ids, X, K)
    held = np.stack([revised[i][:3, 3] for i in stop])
    assert np.abs(held - held[0]).max() < 1e-9  # the stop moved as one
    for i in range(3, 8):  # the lost frames: on the path within a few millimetres
        assert np.linalg.norm(revised[i][:3, 3] - truth[i][:3, 3]) < 0.01


def test_off_and_bounded():
    s = WindowSettings(smoothing=0).smoother()
    s.add(0, np.eye(4), np.zeros((0, 2)), np.zeros(0, np.int64))
    assert not s.enabled and s.smooth({0: np.eye(4), 1: np.eye(4)}, np.zeros(0, np.int64), np.zeros((0, 3)), K) == {}
    assert not WindowSettings(size=0).smoother().enabled  # no window, nothing to anchor on
    bounded = FrameSmoother(0.1, 1.5, max_frames=5)
    for i in range(20):
        bounded.add(i, np.eye(4), np.zeros((0, 2)), np.zeros(0, np.int64))
    assert [f.index for f in bounded.state_dict()["_frames"]] == list(range(15, 20))
    with pytest.raises(ValueError, match="window.smoothing"):
        WindowSettings(smoothing=-1)
