"""Trajectory files: round trips and malformed lines."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from giga.errors import DatasetError
from giga.eval.trajectory_io import read_trajectory, write_kitti, write_tum


def _poses(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, :3, :3] = Rotation.random(n, random_state=seed).as_matrix()
    poses[:, :3, 3] = rng.normal(scale=50.0, size=(n, 3))
    return poses


def test_tum_round_trip(tmp_path):
    stamps, poses = 1305031102.175304 + np.arange(20) * 0.033, _poses(20)
    write_tum(tmp_path / "t.txt", stamps, poses)
    got_stamps, got = read_trajectory(tmp_path / "t.txt", "tum")
    np.testing.assert_allclose(got_stamps, stamps, atol=1e-6)
    np.testing.assert_allclose(got, poses, atol=1e-7)


def test_kitti_round_trip_with_and_without_times(tmp_path):
    poses = _poses(15, seed=1)
    write_kitti(tmp_path / "k.txt", poses)
    stamps, got = read_trajectory(tmp_path / "k.txt", "kitti")
    np.testing.assert_allclose(got, poses, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(stamps, np.arange(15) * 0.1)
    (tmp_path / "times.txt").write_text("\n".join(str(0.25 * i) for i in range(15)))
    stamps, _ = read_trajectory(tmp_path / "k.txt", "kitti", tmp_path / "times.txt")
    np.testing.assert_allclose(stamps, 0.25 * np.arange(15))


def test_real_files_read(test_data):
    stamps, poses = read_trajectory(test_data / "trajectories" / "KITTI_00_gt.txt", "kitti",
                                    test_data / "trajectories" / "KITTI_00_gt_times.txt")
    assert poses.shape == (4541, 4, 4) and stamps.shape == (4541,)
    stamps, poses = read_trajectory(test_data / "trajectories" / "freiburg1_xyz-groundtruth.txt", "tum")
    assert np.all(np.diff(stamps) > 0)
    np.testing.assert_allclose(np.linalg.det(poses[:, :3, :3]), 1.0, atol=1e-9)


@pytest.mark.parametrize(
    ("fmt", "text", "line"),
    [
        ("kitti", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n", 2),
        ("tum", "# header\n0 1 2 3 0 0 0 1\n0.1 1 2 x 0 0 0 1\n", 3),
        ("tum", "0 1 2 3 0 0 0 1\n\n0.1 nan 2 3 0 0 0 1\n", 3),
    ],
)
def test_malformed_line_names_file_and_line(tmp_path, fmt, text, line):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(DatasetError, match=rf"bad\.txt, line {line}:"):
        read_trajectory(path, fmt)


def test_empty_file_gives_empty_arrays(tmp_path):
    write_tum(tmp_path / "empty.txt", np.zeros(0), np.zeros((0, 4, 4)))
    stamps, poses = read_trajectory(tmp_path / "empty.txt", "tum")
    assert stamps.shape == (0,) and poses.shape == (0, 4, 4)


def test_times_count_mismatch_and_missing_file(tmp_path):
    write_kitti(tmp_path / "k.txt", _poses(3))
    (tmp_path / "times.txt").write_text("0\n0.1\n")
    with pytest.raises(DatasetError, match="2 timestamps for 3 poses"):
        read_trajectory(tmp_path / "k.txt", "kitti", tmp_path / "times.txt")
    with pytest.raises(DatasetError, match="cannot read"):
        read_trajectory(tmp_path / "absent.txt", "tum")
