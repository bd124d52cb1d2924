"""Sweeps at scale: jobs through submitit (as on a SLURM cluster, here on this machine) and a tuning study
through Optuna, both on giga's own run folders."""

from __future__ import annotations

import json

import pytest
import yaml
from cli_helpers import NO_MAP, read_metrics, run_cli

TINY = ["tracker=gt", "depth=gt", *NO_MAP, "data.n_frames=6", "data.width=96", "data.height=32"]


@pytest.mark.slow
def test_submitit_runs_a_sweeps_jobs_as_the_slurm_launcher_would(tmp_path):
    sweep = tmp_path / "sweep"
    proc = run_cli("giga", "-m", *TINY, "data.seed=0,1", "hydra/launcher=submitit_local",
                   "hydra.launcher.timeout_min=10", f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for job in ("0", "1"):
        assert read_metrics(sweep / job)["status"] == "completed"
    assert list((sweep / ".submitit").iterdir())  # the jobs went through submitit


def test_a_job_with_bad_input_ends_itself_not_the_sweep(tmp_path):
    """A 22-job table must not lose its other jobs to one missing sequence: they run, and the sweep then
    exits with 1 and one sentence naming the failed job's problem, without a traceback."""
    sweep = tmp_path / "sweep"
    proc = run_cli("giga", "-m", *TINY, "data.n_frames=1,6", f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr[-3000:]
    assert not (sweep / "0" / "metrics.json").exists()  # refused before any frame
    assert read_metrics(sweep / "1")["status"] == "completed"
    assert "a job of the sweep ended with exit code 2: data: synthetic needs n_frames >= 2" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_giga_s_slurm_launcher_config_composes_on_submitit(tmp_path):
    proc = run_cli("giga", *TINY, "hydra/launcher=slurm", "--cfg", "hydra", "--package", "hydra.launcher",
                   cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    launcher = yaml.safe_load(proc.stdout)  # the hydra.launcher package alone
    assert launcher["_target_"].endswith("SlurmLauncher") and launcher["gpus_per_node"] == 1


@pytest.mark.slow
def test_optuna_tunes_the_tracker_on_runs_objective(tmp_path):
    sweep = tmp_path / "sweep"
    proc = run_cli("giga", "+experiment=tune_tracker", "+smoke=small", "hydra.sweeper.n_trials=3",
                   f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    ates = [json.loads((sweep / job / "metrics.json").read_text())["ate_rmse_m"] for job in ("0", "1", "2")]
    best = yaml.safe_load((sweep / "optimization_results.yaml").read_text())
    assert best["best_value"] == pytest.approx(min(ates))
    assert set(best["best_params"]) == {"tracker.keyframes.flow_px", "tracker.min_parallax_px"}


@pytest.mark.slow
def test_jobs_in_parallel_share_one_feature_cache(tmp_path):
    """Two jobs at once (joblib) extract the same frames into one cache: one entry a frame, same tracking."""
    sweep, cache = tmp_path / "sweep", tmp_path / "features"
    proc = run_cli("giga", "-m", "tracker=dfvo", "tracker/features=disk_lightglue", f"tracker.features.cache={cache}",
                   "depth=gt", *NO_MAP, "data.n_frames=8", "data.width=160", "data.height=48",
                   "pipeline.heldout_every=5,6", "hydra/launcher=joblib", f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert len(list(cache.rglob("*.npz"))) == 8 and not list(cache.rglob("*.tmp"))
    assert (sweep / "0" / "trajectory.txt").read_text() == (sweep / "1" / "trajectory.txt").read_text()
