"""Callbacks beside the logger and the viewer (``callbacks.NAME``): built from any installed class, checked first."""

from __future__ import annotations

from cli_helpers import NO_MAP, ORACLE, SMALL, read_metrics, run_cli


def test_a_callback_added_by_name_runs_beside_the_logger(tmp_path):
    run_dir = tmp_path / "run"
    out = run_cli("giga", *SMALL, "data.n_frames=8", *ORACLE, *NO_MAP, "logger=wandb", "logger.mode=offline",
                  "+callbacks.rec._target_=giga.callbacks.rerun_logger.RerunLogger", f"hydra.run.dir={run_dir}",
                  cwd=tmp_path, env={"WANDB_SILENT": "true"})
    assert out.returncode == 0, out.stderr
    assert (run_dir / "run.rrd").stat().st_size > 0  # the rerun recording, in the run folder it was given
    assert (run_dir / "wandb").is_dir()  # and the logger's own
    assert read_metrics(run_dir)["callback_errors"] == []


def test_a_callback_that_names_no_callback_class_is_one_sentence_before_the_run(tmp_path):
    for setting, expected in (("+callbacks.rec.every=3", "callbacks.rec has no _target_"),
                              ("+callbacks.rec._target_=giga.geometry.inverse",
                               "callbacks.rec._target_=giga.geometry.inverse is not a giga.callbacks.base.Callback"),
                              ("+callbacks.rec._target_=giga.nowhere.Thing", "cannot be imported")):
        out = run_cli("giga", *SMALL, *ORACLE, *NO_MAP, setting, f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
        assert out.returncode == 2, (setting, out.stderr)
        assert expected in out.stderr and "Traceback" not in out.stderr, out.stderr
    assert not (tmp_path / "run" / "frames.jsonl").exists()
