"""Every ablation runs whole on this CPU with ``+smoke=small`` and its report has a row per job."""

from __future__ import annotations

import csv

import pytest
from cli_helpers import run_cli

#: experiment -> the setting its jobs differ in, and their number
ABLATIONS = {"ablation_decoder": ("map_additions", 7), "ablation_lod": ("map.lod.levels", 2)}


@pytest.mark.parametrize("experiment", sorted(ABLATIONS))
def test_an_ablation_in_small_runs_every_job_and_reports_them(tmp_path, experiment):
    setting, n_jobs = ABLATIONS[experiment]
    sweep = tmp_path / "sweep"
    proc = run_cli("giga", f"+experiment={experiment}", "+smoke=small", f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = run_cli("giga-report", str(sweep), "--figures", "psnr,map.n_anchors", cwd=tmp_path)
    assert report.returncode == 0, report.stderr[-2000:]
    rows = list(csv.DictReader((sweep / "report.csv").open()))
    assert len(rows) == n_jobs and len({row[setting] for row in rows}) == n_jobs, rows
    assert all(float(row["psnr"]) > 10 and int(row["map.n_anchors"]) > 0 for row in rows), rows
    assert (sweep / "report.png").stat().st_size > 0
