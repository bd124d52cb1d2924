"""Every experiment runs whole on this CPU with ``+smoke=small``, and its report has a row per job with
the paper's figures beside ours where the experiment reproduces one of the paper's tables."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest
import yaml
from cli_helpers import run_cli

EXPERIMENT_FILES = Path(__file__).resolve().parents[1] / "conf" / "experiment"

#: experiment -> the setting its jobs differ in, their number, and extra overrides (the sequence tables run
#: one or two of their sequences here: every job of theirs is the same code on another street; the decoder
#: ablation refines for 30 steps instead of 150, which its 7 jobs spent most of their time on)
EXPERIMENTS = {
    "ablation_decoder": ("map_additions", 7, ("map.refine_iterations=30",)),
    "ablation_lod": ("map.lod.levels", 5, ()),
    "ablation_components": ("component_rows", 5, ("data.n_frames=12", "hydra/launcher=joblib")),  # MonoGS: 3 s a frame
    "gigaslam_kitti": ("loop", 2, ('data.sequence="06"',)),
    "render_kitti": ("data.sequence", 2, ('data.sequence="06","07"',)),
    "drift_kitti": ("data.sequence", 1, ('data.sequence="06"',)),
    "gigaslam_kitti360": ("loop", 2, ("data.sequence=2013_05_28_drive_0003_sync",)),
    "gigaslam_4seasons": ("data.sequence", 1, ("data.sequence=office_loop", "loop=none")),
}
#: the experiments whose jobs differ in one setting: their report has a plot
PLOTTED = {"ablation_decoder", "ablation_lod", "ablation_components", "render_kitti", "gigaslam_kitti",
           "gigaslam_kitti360"}
#: experiment -> (a job's settings, the paper's figure for it): read from giga/eval/paper_tables.yaml
PAPER = {
    "ablation_lod": ({"map.lod.levels": "1"}, "frustum_anchors_total", 411612),
    "ablation_components": ({"component_rows": "without_lc"}, "ate_rmse_m", 2.61),
    "gigaslam_kitti": ({"loop": "none"}, "ate_rmse_m", 2.61),  # KITTI 06 without loop closure
    "render_kitti": ({"data.sequence": "07"}, "psnr", 24.88),
    "drift_kitti": ({"data.sequence": "06"}, "kitti_t_err_pct", 1.6),
    "gigaslam_kitti360": ({"loop": "dbow"}, "ate_rmse_m", 27.55),
    "gigaslam_4seasons": ({"data.sequence": "office_loop"}, "ate_rmse_m", 36.85),  # without loop closure
}


@pytest.mark.parametrize("experiment", sorted(EXPERIMENTS))
def test_an_experiment_in_small_runs_every_job_and_reports_them(tmp_path, experiment):
    setting, n_jobs, extra = EXPERIMENTS[experiment]
    sweep = tmp_path / "sweep"
    proc = run_cli("giga", f"+experiment={experiment}", "+smoke=small", *extra, f"hydra.sweep.dir={sweep}",
                   cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = run_cli("giga-report", str(sweep), "--figures", "ate_rmse_m,psnr,map.n_anchors", cwd=tmp_path)
    assert report.returncode == 0, report.stderr[-2000:]
    rows = list(csv.DictReader((sweep / "report.csv").open()))
    assert len(rows) == n_jobs and len({row[setting] for row in rows}) == n_jobs, rows
    assert all(row["ate_rmse_m"] for row in rows), rows
    if experiment.startswith("ablation_") and experiment != "ablation_components":  # the map on true poses
        assert all(float(row["psnr"]) > 10 and int(row["map.n_anchors"]) > 0 for row in rows), rows
    if experiment in PAPER:
        where, figure, published = PAPER[experiment]
        row = next(r for r in rows if all(r[k] == v for k, v in where.items()))
        assert float(row[f"paper_{figure}"]) == published
        if row.get(figure):  # KITTI's drift needs 100 m segments: none in a 24 m drive
            assert float(row[f"diff_{figure}"]) == pytest.approx(float(row[figure]) - published)
    assert (sweep / "report.png").is_file() == (experiment in PLOTTED)
    # the tracking tables (ATE): every job's trajectory on one picture
    assert (sweep / "trajectories.png").is_file() == (experiment in {"ablation_components", "gigaslam_kitti",
                                                                     "gigaslam_kitti360", "gigaslam_4seasons"})


@pytest.mark.parametrize("experiment, jobs", [("gigaslam_kitti", 22), ("render_kitti", 11), ("drift_kitti", 11),
                                              ("gigaslam_kitti360", 18), ("gigaslam_4seasons", 10)])
def test_the_kitti_tables_sweep_every_sequence(experiment, jobs):
    params = yaml.safe_load((EXPERIMENT_FILES / f"{experiment}.yaml").read_text())["hydra"]["sweeper"]["params"]
    assert math.prod(len(str(v).split(",")) for v in params.values()) == jobs


@pytest.mark.parametrize("experiment", ["gigaslam_kitti", "render_kitti", "drift_kitti", "gigaslam_kitti360",
                                        "gigaslam_4seasons", "ablation_components"])
def test_a_kitti_experiment_without_data_root_is_one_sentence(tmp_path, experiment):
    proc = run_cli("giga", f"+experiment={experiment}", cwd=tmp_path)
    assert proc.returncode == 2 and "data.root" in proc.stderr and "Traceback" not in proc.stderr
