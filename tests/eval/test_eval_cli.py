"""giga-eval on real trajectory pairs, checked against evo's own command line."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from giga.cli.eval import main
from giga.eval.run_folder import write_trajectories
from giga.eval.trajectory_io import read_trajectory

EVO_APE = Path(sys.executable).with_name("evo_ape")


def _giga_eval(capsys, *argv: str) -> dict:
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def _evo_ape_rmse(tmp_path: Path, *argv: str) -> float:
    """The APE rmse evo_ape reports, at full precision (its results file, not its 6-digit table)."""
    if not EVO_APE.is_file():
        pytest.skip(f"evo_ape not found beside {sys.executable}")
    env = dict(os.environ, HOME=str(tmp_path), MPLBACKEND="Agg")
    results = tmp_path / "evo_ape.zip"
    out = subprocess.run([str(EVO_APE), *argv, "--save_results", str(results)], capture_output=True, text=True,
                         env=env, timeout=120, check=True)
    rmse = json.loads(zipfile.ZipFile(results).read("stats.json"))["rmse"]
    assert f"{rmse:.6f}" in out.stdout  # the same number evo prints
    return float(rmse)


def test_kitti00_orb_matches_evo_ape(test_data, tmp_path, capsys):
    est, gt = test_data / "trajectories" / "KITTI_00_ORB.txt", test_data / "trajectories" / "KITTI_00_gt.txt"
    ours = _giga_eval(capsys, "--est", str(est), "--gt", str(gt), "--format", "kitti")
    evo = _evo_ape_rmse(tmp_path, "kitti", str(gt), str(est), "-as")
    assert ours["ate_rmse_m"] == pytest.approx(evo, rel=1e-6)
    assert ours["ate_frames"] == 4541 and ours["ate_alignment"] == "sim3"


def test_tum_pair_associated_by_time_matches_evo_ape(test_data, tmp_path, capsys):
    folder = test_data / "trajectories"
    est, gt = folder / "freiburg1_xyz-ORB_kf_mono.txt", folder / "freiburg1_xyz-groundtruth.txt"
    ours = _giga_eval(capsys, "--est", str(est), "--gt", str(gt), "--format", "tum", "--align", "sim3")
    evo = _evo_ape_rmse(tmp_path, "tum", str(gt), str(est), "-as")
    assert ours["ate_rmse_m"] == pytest.approx(evo, rel=1e-6)
    n_est = len(read_trajectory(est, "tum")[0])
    assert 3 <= ours["ate_frames"] <= n_est
    assert ours["kitti_t_err_pct"] is None  # a desk-sized path is shorter than 100 m


def test_run_dir_mode(test_data, tmp_path, capsys):
    stamps, gt = read_trajectory(test_data / "trajectories" / "KITTI_00_gt.txt", "kitti")
    est = gt[:300].copy()
    est[:, :3, 3] += np.random.default_rng(0).normal(scale=0.2, size=(300, 3))
    write_trajectories(tmp_path / "run", stamps[:300], est, np.arange(300) % 5 == 0, gt[:300])
    metrics = _giga_eval(capsys, str(tmp_path / "run"), "--align", "se3")
    assert metrics["ate_alignment"] == "se3" and 0.1 < metrics["ate_rmse_m"] < 0.5
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["ate_rmse_m"] == metrics["ate_rmse_m"]


@pytest.mark.parametrize(
    "argv",
    [
        ["--est", "KITTI_00_ORB.txt", "--gt", "KITTI_06_gt.txt", "--format", "kitti"],  # lengths differ
        ["--est", "missing.txt", "--gt", "KITTI_06_gt.txt", "--format", "kitti"],
        ["--est", "KITTI_00_ORB.txt", "--format", "kitti"],  # no --gt
        ["some_run", "--est", "KITTI_00_ORB.txt"],
        ["--est", "fr2_desk_ORB_kf_mono.txt", "--gt", "freiburg1_xyz-groundtruth.txt", "--format", "tum"],  # no match
    ],
)
def test_user_errors_are_one_line_exit_2(test_data, capsys, argv):
    argv = [str(test_data / "trajectories" / a) if a.endswith(".txt") else a for a in argv]
    try:
        code = main(argv)
    except SystemExit as e:
        code = e.code
    captured = capsys.readouterr()
    assert code == 2 and captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("giga-eval: error:") and "Traceback" not in captured.err
