"""The run folder contract: written once, read back, re-evaluated."""

from __future__ import annotations

import json

import numpy as np
import pytest

from giga.errors import DatasetError
from giga.eval.run_folder import evaluate_run, read_run, write_trajectories
from giga.eval.trajectory import evaluate_trajectory
from giga.eval.trajectory_io import read_trajectory


@pytest.fixture(scope="module")
def run(test_data, tmp_path_factory):
    """A run folder of 400 KITTI 00 frames: a noisy, half-scale estimate, every 4th frame a keyframe."""
    folder = test_data / "trajectories"
    stamps, gt = read_trajectory(folder / "KITTI_00_gt.txt", "kitti", folder / "KITTI_00_gt_times.txt")
    stamps, gt = stamps[:400], gt[:400]
    est = gt.copy()
    est[:, :3, 3] = 0.5 * est[:, :3, 3] + np.random.default_rng(1).normal(scale=0.1, size=(400, 3))
    mask = np.arange(400) % 4 == 0
    run_dir = tmp_path_factory.mktemp("run")
    write_trajectories(run_dir, stamps, est, mask, gt)
    return run_dir, stamps, est, gt, mask


def test_files_and_read_back(run):
    run_dir, stamps, est, gt, mask = run
    for name in ("trajectory.txt", "trajectory_kitti.txt", "keyframes.txt", "groundtruth.txt"):
        assert (run_dir / name).is_file(), name
    got_stamps, got_est, got_gt, got_mask = read_run(run_dir)
    np.testing.assert_allclose(got_stamps, stamps, atol=1e-9)
    np.testing.assert_allclose(got_est, est, atol=1e-6)
    np.testing.assert_allclose(got_gt, gt, atol=1e-6)
    np.testing.assert_array_equal(got_mask, mask)
    np.testing.assert_allclose(read_trajectory(run_dir / "trajectory_kitti.txt", "kitti")[1], est, atol=1e-6)


def test_evaluate_run_merges_metrics_and_plots(run):
    run_dir, stamps, est, gt, mask = run
    (run_dir / "metrics.json").write_text(json.dumps({"psnr_db": 21.5, "ate_rmse_m": 123.0}))
    metrics = evaluate_run(run_dir, "sim3")
    expected = evaluate_trajectory(est, gt, stamps, mask, "sim3")
    assert metrics["ate_rmse_m"] == pytest.approx(expected["ate_rmse_m"], rel=1e-5)
    assert metrics["ate_rmse_keyframes_m"] == pytest.approx(expected["ate_rmse_keyframes_m"], rel=1e-5)
    assert json.loads((run_dir / "metrics.json").read_text()) == metrics
    assert metrics["psnr_db"] == 21.5  # the keys the trajectory evaluation does not own are kept
    assert (run_dir / "trajectory.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_run_without_ground_truth(run, tmp_path):
    _, stamps, est, _, mask = run
    write_trajectories(tmp_path, stamps, est, mask)
    assert read_run(tmp_path)[2] is None
    metrics = evaluate_run(tmp_path)
    assert metrics["ate_rmse_m"] is None and metrics["kitti_t_err_pct"] is None
    assert "no ground truth" in metrics["eval_note"]
    assert json.loads((tmp_path / "metrics.json").read_text())["eval_note"] == metrics["eval_note"]
    assert (tmp_path / "trajectory.png").is_file()


def test_keyframe_not_in_trajectory_is_a_dataset_error(run, tmp_path):
    _, stamps, est, _, mask = run
    write_trajectories(tmp_path, stamps, est, mask)
    (tmp_path / "keyframes.txt").write_text("999.5 0 0 0 0 0 0 1\n")
    with pytest.raises(DatasetError, match="999.5"):
        read_run(tmp_path)


def test_run_without_keyframes(run, tmp_path):
    _, stamps, est, gt, _ = run
    write_trajectories(tmp_path, stamps, est, np.zeros(len(est), bool), gt)
    assert not read_run(tmp_path)[3].any()
    metrics = evaluate_run(tmp_path)
    assert metrics["ate_rmse_keyframes_m"] is None and metrics["ate_rmse_m"] > 0
