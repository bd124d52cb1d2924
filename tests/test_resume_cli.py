"""``giga resume=RUN_DIR``: a run killed with ``kill -9`` goes on from its checkpoint to the same end."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest
from cli_helpers import BIN, read_metrics, run_cli

from giga.eval.trajectory_io import read_trajectory

# A real tracker and map, small enough for CI; the loop detector in the caller, so the run is deterministic.
ARGS = ["data.n_frames=40", "data.width=320", "data.height=96", "tracker/features=sift", "depth=gt",
        "map=hash_lod_cpu", "map.iterations=2", "map.render_width=160", "map.refine_iterations=5",
        "loop.asynchronous=false", "checkpoint.every_keyframes=2", "eval.image_metrics=false", "output.progress=log"]


def killed_after_a_checkpoint(run_dir, cwd) -> int:
    """Start a run, ``kill -9`` it a few frames after its second checkpoint; the frames it journaled."""
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    proc = subprocess.Popen([str(BIN / "giga"), *ARGS, f"hydra.run.dir={run_dir}"], cwd=cwd, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline, seen = time.monotonic() + 300, set()
    try:
        while time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()[1][-3000:]
            if (run_dir / "checkpoint.pt").is_file():
                seen.add((run_dir / "checkpoint.pt").stat().st_mtime_ns)
            journal = run_dir / "frames.jsonl"
            if len(seen) >= 2 and journal.read_text().count("\n") >= 20:
                break
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    return (run_dir / "frames.jsonl").read_text().count("\n")


@pytest.mark.slow
def test_kill_9_then_resume_ends_where_the_uninterrupted_run_ends(tmp_path):
    whole = tmp_path / "whole"
    done = run_cli("giga", *ARGS, f"hydra.run.dir={whole}", cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    kept = {"checkpoint.pt", "checkpoint.parts", "spill"}
    assert not kept & {p.name for p in whole.iterdir()}  # a completed run keeps none of them

    run_dir = tmp_path / "killed"
    journaled = killed_after_a_checkpoint(run_dir, tmp_path)
    assert 20 <= journaled < 40 and read_metrics(run_dir)["status"] == "running"
    assert (run_dir / "checkpoint.pt").is_file() and (run_dir / "spill").is_dir()
    assert list((run_dir / "checkpoint.parts").glob("*.pt"))  # the loop database's entries, the graph's edges
    resumed = run_cli("giga", f"resume={run_dir}", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert "resuming from" in (run_dir / "giga.log").read_text()
    metrics = read_metrics(run_dir)
    assert metrics["status"] == "completed" and metrics["n_frames"] == 40 == read_metrics(whole)["n_frames"]
    stamps, poses = read_trajectory(run_dir / "trajectory.txt", "tum")
    whole_stamps, whole_poses = read_trajectory(whole / "trajectory.txt", "tum")
    np.testing.assert_array_equal(stamps, whole_stamps)
    assert np.abs(poses - whole_poses).max() < 1e-6
    lines = [json.loads(line) for line in (run_dir / "frames.jsonl").read_text().splitlines()]
    assert [line["index"] for line in lines] == list(range(40))  # the journal restarted from the checkpoint
    assert not kept & {p.name for p in run_dir.iterdir()}


def test_resume_refuses_what_it_cannot_continue_in_one_sentence(tmp_path):
    missing = run_cli("giga", f"resume={tmp_path / 'nowhere'}", cwd=tmp_path)
    assert missing.returncode == 2 and missing.stderr.count("\n") == 1
    assert "holds no checkpoint.pt to resume from" in missing.stderr
    extra = run_cli("giga", f"resume={tmp_path}", "data.n_frames=3", cwd=tmp_path)
    assert extra.returncode == 2 and "give no other arguments (got data.n_frames=3)" in extra.stderr
    (tmp_path / "checkpoint.pt").write_bytes(b"not a checkpoint")
    (tmp_path / ".hydra").mkdir()
    (tmp_path / ".hydra" / "overrides.yaml").write_text("- data.n_frames=3\n- tracker=gt\n")
    (tmp_path / "metrics.json").write_text('{"status": "interrupted"}\n')
    cut = run_cli("giga", f"resume={tmp_path}", cwd=tmp_path)
    assert cut.returncode == 2 and "Traceback" not in cut.stderr
    assert "is not a readable giga checkpoint" in cut.stderr
    assert read_metrics(tmp_path)["status"] == "interrupted"  # a refused resume leaves the run as it was
