"""Faults on real KITTI frames: SIGTERM and kill -9 mid-run, two runs on one folder, a file-size
limit, an unwritable folder. Each ends with one clear sentence and what was computed on disk."""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import time

import numpy as np
import pytest
from cli_helpers import BIN, NO_MAP, read_metrics, run_cli

from giga.eval.trajectory_io import read_trajectory

pytestmark = pytest.mark.slow


def tracking_args(kitti_root, sequence, run_dir):
    return ["data=kitti", f"data.root={kitti_root}", f"data.sequence={sequence}", "tracker=dfvo",
            "tracker/features=sift", "depth=none", *NO_MAP, f"hydra.run.dir={run_dir}"]


def start(args, cwd):
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    return subprocess.Popen([str(BIN / "giga"), *args], cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def wait_for_frames(run_dir, n, proc, timeout=300):
    """Block until the journal holds ``n`` frames (the run is mid-sequence)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()[1][-3000:]
        if (run_dir / "frames.jsonl").is_file() and journal_frames(run_dir) >= n:
            return
        time.sleep(0.1)
    raise TimeoutError(f"{run_dir / 'frames.jsonl'} did not reach {n} frames")


def journal_frames(run_dir) -> int:
    """Frames in the journal: distinct indices of its whole lines (a revised frame has several)."""
    lines = (run_dir / "frames.jsonl").read_text().split("\n")[:-1]
    return len({json.loads(line)["index"] for line in lines})


def no_traceback(*texts):
    return not any("Traceback" in t for t in texts)


def test_sigterm_mid_run_writes_everything_and_a_second_run_is_refused(tmp_path, kitti_root):
    run_dir = tmp_path / "run"
    first = start(tracking_args(kitti_root, "07", run_dir), tmp_path)
    wait_for_frames(run_dir, 20, first)
    config = (run_dir / ".hydra" / "config.yaml").read_text()
    second = run_cli("giga", *tracking_args(kitti_root, "07", run_dir), cwd=tmp_path)
    assert second.returncode == 2 and second.stderr.strip().count("\n") == 0, second.stderr
    assert "in use by another giga run" in second.stderr
    assert (run_dir / ".hydra" / "config.yaml").read_text() == config  # refused before Hydra wrote into it
    first.send_signal(signal.SIGTERM)
    out, err = first.communicate(timeout=120)
    assert first.returncode == 143, err[-3000:]
    assert no_traceback(out, err) and "giga interrupted (exit 143)" in out
    metrics = read_metrics(run_dir)
    n = metrics["n_frames"]
    assert metrics["status"] == "interrupted" and 20 <= n < 160 and metrics["ate_frames"] == n
    stamps, poses = read_trajectory(run_dir / "trajectory.txt", "tum")
    assert len(stamps) == n == journal_frames(run_dir) and np.isfinite(poses).all()


def test_kill_9_leaves_a_journal_that_giga_eval_scores(tmp_path, kitti_root):
    run_dir = tmp_path / "run"
    proc = start(tracking_args(kitti_root, "07", run_dir), tmp_path)
    wait_for_frames(run_dir, 20, proc)
    proc.kill()
    proc.communicate(timeout=60)
    assert read_metrics(run_dir)["status"] == "running" and not (run_dir / "trajectory.txt").exists()
    n = journal_frames(run_dir)
    evaluated = run_cli("giga-eval", str(run_dir), cwd=tmp_path)
    assert evaluated.returncode == 0, evaluated.stderr
    metrics = json.loads(evaluated.stdout)
    assert metrics["status"] == "interrupted" and metrics["ate_frames"] == n >= 20
    assert metrics["ate_rmse_m"] < 1.0
    again = run_cli("giga", *tracking_args(kitti_root, "07", run_dir), cwd=tmp_path)
    assert again.returncode == 2 and "already holds a run" in again.stderr


def test_a_file_size_limit_switches_the_journal_off_without_a_traceback(tmp_path, kitti_root):
    """``ulimit -f``: frames.jsonl hits the limit mid-run; the run goes on and writes the rest."""
    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))

    run_dir = tmp_path / "run"
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    proc = subprocess.run([str(BIN / "giga"), *tracking_args(kitti_root, "06", run_dir)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, preexec_fn=limit, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert no_traceback(proc.stdout, proc.stderr)
    assert "JournalCallback.on_frame failed (OSError: [Errno 27] File too large); switched off" in proc.stdout
    metrics = read_metrics(run_dir)
    journal, *others = metrics["callback_errors"]
    assert metrics["n_frames"] == 51 and journal.startswith("JournalCallback.on_frame failed")
    assert all(o.startswith("checkpoint ") and o.endswith("checkpoints switched off") for o in others)
    stamps, poses = read_trajectory(run_dir / "trajectory.txt", "tum")
    assert len(stamps) == 51 and np.isfinite(poses).all()


def test_an_unwritable_run_folder_is_one_sentence(tmp_path):
    proc = run_cli("giga", "hydra.run.dir=/proc/giga-run", cwd=tmp_path)
    assert proc.returncode == 2 and no_traceback(proc.stdout, proc.stderr)
    assert proc.stderr.strip() == ("giga: error: hydra.run.dir=/proc/giga-run: cannot create /proc/giga-run "
                                   "(No such file or directory): give a writable folder")


def test_a_folder_that_cannot_take_the_outputs_is_one_sentence(tmp_path, monkeypatch):
    """A full disk at the final write (the journal already holds the poses): OutputError, exit 1."""
    from giga import outputs
    from giga.cli.main import _write_outputs, exit_code
    from giga.errors import OutputError
    from giga.pipeline import RunResult

    def full_disk(*args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(outputs, "write_run", full_disk)
    with pytest.raises(OutputError, match=r"cannot write the outputs to .* \(No space left on device\): free space"):
        _write_outputs(tmp_path, RunResult(), None, None, [], None)
    assert exit_code("failed") == 1


def test_sigterm_while_the_outputs_are_written_lets_them_finish_and_a_second_stops(caplog):
    from giga.cli.main import Terminated, _outputs_first

    before, written = signal.getsignal(signal.SIGTERM), []
    with _outputs_first():
        os.kill(os.getpid(), signal.SIGTERM)
        written.append("metrics.json")  # the writing goes on after the signal
    assert written == ["metrics.json"] and "finishing them first" in caplog.text
    with pytest.raises(Terminated), _outputs_first():
        os.kill(os.getpid(), signal.SIGTERM)
        os.kill(os.getpid(), signal.SIGTERM)
        written.append("never")
    assert written == ["metrics.json"]
    assert signal.getsignal(signal.SIGTERM) is before  # what was there before is back
