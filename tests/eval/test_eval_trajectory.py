"""Trajectory metrics through evo: ATE, RPE, keyframe ATE, alignment."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from giga.eval.trajectory import AlignmentError, align_trajectory, evaluate_trajectory
from giga.eval.trajectory_io import read_trajectory


@pytest.fixture(scope="module")
def kitti00(test_data):
    folder = test_data / "trajectories"
    stamps, gt = read_trajectory(folder / "KITTI_00_gt.txt", "kitti", folder / "KITTI_00_gt_times.txt")
    _, est = read_trajectory(folder / "KITTI_00_ORB.txt", "kitti")
    return stamps, est, gt


def _sim3(scale: float) -> np.ndarray:
    S = np.eye(4)
    S[:3, :3] = scale * Rotation.from_rotvec([0.3, -1.1, 0.4]).as_matrix()
    S[:3, 3] = [12.0, -4.0, 30.0]
    return S


def test_identical_trajectories_have_zero_errors(kitti00):
    stamps, _, gt = kitti00
    n = 600
    mask = np.arange(n) % 7 == 0
    m = evaluate_trajectory(gt[:n], gt[:n], stamps[:n], mask)
    for key in ("ate_rmse_m", "ate_rmse_keyframes_m", "rpe_trans_m", "rpe_rot_deg", "kitti_t_err_pct"):
        assert m[key] == pytest.approx(0.0, abs=1e-6), key
    assert m["ate_frames"] == n and m["ate_alignment"] == "sim3" and m["eval_note"] is None


def test_ate_invariant_to_sim3_of_estimate(kitti00):
    stamps, est, gt = (a[:1500] for a in kitti00)
    base = evaluate_trajectory(est, gt, stamps)
    moved = evaluate_trajectory(_sim3(3.7) @ est, gt, stamps)
    assert moved["ate_rmse_m"] == pytest.approx(base["ate_rmse_m"], rel=1e-6)
    assert moved["rpe_trans_m"] == pytest.approx(base["rpe_trans_m"], rel=1e-6)
    assert moved["rpe_rot_deg"] == pytest.approx(base["rpe_rot_deg"], rel=1e-6)
    # the devkit drift sees the raw estimate: a scale error shows, a rigid motion does not
    assert moved["kitti_t_err_pct"] > 100.0
    rigid = evaluate_trajectory(_sim3(1.0) @ est, gt, stamps)
    assert rigid["kitti_t_err_pct"] == pytest.approx(base["kitti_t_err_pct"], rel=1e-6)


def test_alignments_differ_as_expected(kitti00):
    stamps, est, gt = (a[:1500] for a in kitti00)
    scaled = est.copy()
    scaled[:, :3, 3] *= 0.5
    sim3 = evaluate_trajectory(scaled, gt, stamps, alignment="sim3")["ate_rmse_m"]
    se3 = evaluate_trajectory(scaled, gt, stamps, alignment="se3")["ate_rmse_m"]
    none = evaluate_trajectory(scaled, gt, stamps, alignment="none")["ate_rmse_m"]
    assert sim3 < 1.0 < se3 <= none
    aligned = align_trajectory(scaled, gt, "sim3")
    np.testing.assert_allclose(np.sqrt(np.mean(np.sum((aligned[:, :3, 3] - gt[:, :3, 3]) ** 2, axis=1))), sim3)


def test_too_few_or_degenerate_poses_give_none():
    poses = np.tile(np.eye(4), (2, 1, 1))
    m = evaluate_trajectory(poses, poses, np.arange(2.0), np.ones(2, bool))
    assert m["ate_rmse_m"] is None and m["rpe_trans_m"] is None and m["ate_rmse_keyframes_m"] is None
    assert m["kitti_t_err_pct"] is None and "at least 3 poses" in m["eval_note"]
    m = evaluate_trajectory(np.tile(np.eye(4), (5, 1, 1)), np.tile(np.eye(4), (5, 1, 1)), np.arange(5.0))
    assert m["ate_rmse_m"] is None and "Degenerate" in m["eval_note"]
    with pytest.raises(AlignmentError):
        align_trajectory(np.tile(np.eye(4), (5, 1, 1)), np.tile(np.eye(4), (5, 1, 1)), "se3")


def test_keyframe_ate_aligns_keyframes_on_their_own(kitti00):
    stamps, est, gt = (a[:1500] for a in kitti00)
    mask = np.arange(len(est)) % 10 == 0
    m = evaluate_trajectory(est, gt, stamps, mask)
    alone = evaluate_trajectory(est[mask], gt[mask], stamps[mask])
    assert m["ate_rmse_keyframes_m"] == pytest.approx(alone["ate_rmse_m"], rel=1e-12)
    assert evaluate_trajectory(est, gt, stamps, np.arange(len(est)) < 2)["ate_rmse_keyframes_m"] is None


def test_bad_input_raises_clear_value_errors(kitti00):
    stamps, est, gt = kitti00
    broken = est[:50].copy()
    broken[17, 0, 3] = np.nan
    with pytest.raises(ValueError, match="non-finite values .* frame 17"):
        evaluate_trajectory(broken, gt[:50], stamps[:50])
    with pytest.raises(ValueError, match="differ in length"):
        evaluate_trajectory(est[:50], gt[:40], stamps[:50])
    with pytest.raises(ValueError, match="unknown alignment"):
        evaluate_trajectory(est[:50], gt[:50], stamps[:50], alignment="sim4")
