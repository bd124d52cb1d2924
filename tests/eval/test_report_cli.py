"""giga-report and giga-eval on a real sweep's folder: every job, side by side."""

from __future__ import annotations

import csv
import io
import json

import pytest
from cli_helpers import NO_MAP, ORACLE, SMALL, run_cli

from giga.cli.eval import main as eval_main
from giga.cli.report import main as report_main


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    cwd = tmp_path_factory.mktemp("sweep")
    proc = run_cli("giga", "-m", *SMALL, *ORACLE, *NO_MAP, "data.n_frames=8", "tracker.max_interval=2,4",
                   f"hydra.sweep.dir={cwd}/ablation", cwd=cwd)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return cwd / "ablation"


def test_the_report_puts_the_jobs_side_by_side(sweep, capsys):
    assert report_main([str(sweep)]) == 0
    printed = capsys.readouterr().out
    assert "| job | tracker.max_interval | status | ate_rmse_m |" in printed
    rows = list(csv.DictReader(io.StringIO((sweep / "report.csv").read_text())))
    assert [(r["job"], r["tracker.max_interval"], r["status"]) for r in rows] == [("0", "2", "completed"),
                                                                                 ("1", "4", "completed")]
    for row in rows:  # the figures are the jobs' own
        metrics = json.loads((sweep / row["job"] / "metrics.json").read_text())
        assert float(row["fps"]) == metrics["fps"]
    assert (sweep / "report.md").read_text() in printed
    assert (sweep / "report.png").stat().st_size > 0  # one setting varies: each figure against it


def test_figures_inside_groups_are_reached_by_dotted_keys(sweep, tmp_path, capsys):
    assert report_main([str(sweep), "--out", str(tmp_path), "--figures", "n_keyframes,stage_s.tracking"]) == 0
    rows = list(csv.DictReader(io.StringIO((tmp_path / "report.csv").read_text())))
    tracking = [json.loads((sweep / r["job"] / "metrics.json").read_text())["stage_s"]["tracking"] for r in rows]
    assert [float(r["stage_s.tracking"]) for r in rows] == tracking
    assert int(rows[0]["n_keyframes"]) > int(rows[1]["n_keyframes"])  # a keyframe every 2 frames, then every 4


def test_giga_eval_evaluates_every_job_of_a_sweep(sweep, capsys):
    assert eval_main([str(sweep)]) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert sorted(metrics) == ["0", "1"] and all(m["ate_frames"] == 8 for m in metrics.values())


def test_folders_that_hold_no_run_are_one_clear_line(tmp_path, capsys):
    assert report_main([str(tmp_path)]) == 2
    assert "holds no run folder" in capsys.readouterr().err
    (tmp_path / "a").mkdir()
    assert report_main([str(tmp_path / "a"), str(tmp_path / "missing")]) == 2
    assert "is not a folder" in capsys.readouterr().err
