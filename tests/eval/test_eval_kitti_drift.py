"""KITTI devkit drift: analytic values and a loop-for-loop port of the devkit."""

from __future__ import annotations

import time

import numpy as np
import pytest

from giga.eval.kitti_drift import kitti_drift, kitti_drift_reference
from giga.eval.trajectory_io import read_trajectory


def _straight(n: int, step: float) -> np.ndarray:
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, 2, 3] = np.arange(n) * step
    return poses


def _scaled(poses: np.ndarray, s: float) -> np.ndarray:
    out = poses.copy()
    out[:, :3, 3] *= s
    return out


@pytest.fixture(scope="module")
def kitti00(test_data):
    folder = test_data / "trajectories"
    _, gt = read_trajectory(folder / "KITTI_00_gt.txt", "kitti")
    _, est = read_trajectory(folder / "KITTI_00_ORB.txt", "kitti")
    return est, gt


def test_identical_is_zero_and_straight_scale_is_exact():
    gt = _straight(2000, 0.5)
    t_err, r_err = kitti_drift(gt, gt)
    assert t_err == pytest.approx(0.0, abs=1e-12) and r_err == pytest.approx(0.0, abs=1e-12)
    t_err, r_err = kitti_drift(_scaled(gt, 1.05), gt)
    # segments end at the first frame past the length, up to one 0.5 m step beyond it
    assert t_err == pytest.approx(5.0, rel=6e-3) and t_err >= 5.0
    assert r_err == pytest.approx(0.0, abs=1e-12)


def test_short_path_gives_none():
    assert kitti_drift(_straight(51, 1.0), _straight(51, 1.0)) == (None, None)


def test_scaled_real_kitti00(kitti00):
    _, gt = kitti00
    start = time.perf_counter()
    t_err, r_err = kitti_drift(_scaled(gt, 1.05), gt)
    assert time.perf_counter() - start < 0.5
    # the error is |s - 1| times the chord of each segment: below 5 % on a curved path
    assert 2.5 < t_err <= 5.0
    assert r_err == pytest.approx(0.0, abs=1e-6)
    t_err, r_err = kitti_drift(gt, gt)
    assert t_err == pytest.approx(0.0, abs=1e-9) and r_err == pytest.approx(0.0, abs=1e-6)


def test_matches_devkit_loops_and_published_orb_slam2(kitti00):
    est, gt = kitti00
    ref = kitti_drift_reference(est[:1200], gt[:1200])
    assert kitti_drift(est[:1200], gt[:1200]) == pytest.approx(ref, rel=1e-9)
    t_err, r_err = kitti_drift(est, gt)
    # ORB-SLAM2 (stereo) on KITTI 00, as published on the KITTI benchmark: 0.70 %, 0.25 deg / 100 m
    assert t_err == pytest.approx(0.70, abs=0.01) and r_err == pytest.approx(0.25, abs=0.01)


def test_rigid_motion_of_estimate_does_not_change_drift(kitti00):
    est, gt = kitti00
    motion = np.eye(4)
    c, s = np.cos(0.7), np.sin(0.7)
    motion[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    motion[:3, 3] = [10.0, -3.0, 250.0]
    assert kitti_drift(motion @ est, gt) == pytest.approx(kitti_drift(est, gt), rel=1e-7)
