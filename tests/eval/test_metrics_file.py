"""metrics.json's table (giga/eval/metrics_file.py): the files runs write satisfy it, and the tools use it."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import jsonschema
import pytest
from cli_helpers import NO_MAP, ORACLE, SMALL, read_metrics, run_cli

from giga.cli.main import EXIT_CODES
from giga.eval.metrics_file import STATUSES, json_schema, markdown, problems, unknown_figure, write_metrics

DOCS = Path(__file__).parents[2] / "docs" / "metrics.md"


def test_the_schema_is_a_valid_json_schema():
    jsonschema.Draft202012Validator.check_schema(json_schema())


def test_a_run_with_a_map_writes_only_what_the_table_holds(map_run):
    metrics = read_metrics(map_run)  # validated against the schema by jsonschema
    assert problems(metrics) == []
    assert metrics["schema_version"] == 1 and metrics["status"] == "completed"
    assert metrics["psnr"] is not None and metrics["ate_rmse_m"] is not None


def test_the_table_refuses_what_it_does_not_hold():
    good = {"status": "completed", "n_frames": 3, "stage_s": {"tracking": 1.5},
            "fallbacks": {"map": {"requested": "hash_lod", "used": "hash_lod_cpu", "reason": "no CUDA"}}}
    assert problems(good) == []
    assert problems({**good, "psnrr": 20.0}) == ["unknown key 'psnrr'"]
    assert problems({**good, "n_frames": 3.5})[0].startswith("n_frames is float")
    assert problems({**good, "n_frames": True})[0].startswith("n_frames is bool")
    assert problems({**good, "status": "done"})[0].startswith("status 'done' is none of")
    assert problems({**good, "stage_s": {"tracking": "slow"}}) == ["stage_s.tracking is str, not number"]
    assert problems({**good, "fallbacks": {"map": {"used": "x"}}}) == ["fallbacks.map needs requested, used, reason"]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({**good, "psnrr": 20.0}, json_schema())


def test_an_unknown_key_is_logged_and_the_figures_are_written_all_the_same(tmp_path, caplog):
    with caplog.at_level(logging.ERROR, logger="giga"):
        written = write_metrics(tmp_path / "metrics.json", {"status": "completed", "ate_rmse_mm": 0.1})
    assert "unknown key 'ate_rmse_mm'" in caplog.text
    assert json.loads((tmp_path / "metrics.json").read_text()) == written
    assert written["ate_rmse_mm"] == 0.1 and written["schema_version"] == 1


def test_every_status_has_an_exit_code():
    assert set(STATUSES) - {"running"} <= set(EXIT_CODES)


def test_docs_list_the_table_as_it_is():
    assert DOCS.read_text() == markdown(), "regenerate: python -m giga.eval.metrics_file > docs/metrics.md"


def test_figures_are_named_or_refused_with_the_closest_key():
    assert unknown_figure("ate_rmse_m") is None and unknown_figure("map.n_anchors") is None
    assert "did you mean ate_rmse_m" in unknown_figure("ate_rmse")
    assert unknown_figure("psnr.train") is not None  # psnr is a number, not a group


def test_giga_eval_prints_the_schema(tmp_path):
    out = run_cli("giga-eval", "--schema", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout) == json_schema()


def test_a_misspelt_report_figure_is_one_sentence(map_run, tmp_path):
    out = run_cli("giga-report", str(map_run), "--figures", "ate_rmse,psnr", "--out", str(tmp_path), cwd=tmp_path)
    assert out.returncode == 2
    assert "'ate_rmse' is not a metrics.json figure; did you mean ate_rmse_m" in out.stderr
    assert "Traceback" not in out.stderr


def test_a_misspelt_objective_stops_the_run_before_it_starts(tmp_path):
    out = run_cli("giga", *SMALL, *ORACLE, *NO_MAP, "eval.objective=ate_rmse", f"hydra.run.dir={tmp_path / 'run'}",
                  cwd=tmp_path)
    assert out.returncode == 2
    assert "eval.objective: 'ate_rmse' is not a metrics.json figure; did you mean ate_rmse_m" in out.stderr
    assert not (tmp_path / "run" / "metrics.json").exists()
