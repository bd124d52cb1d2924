"""``kill -9`` at random frames, then ``giga resume=``: the same end, and what checkpoints cost.

Runs one synthetic run to its end (the baseline), then ``--kills`` runs of the same config, each
killed with SIGKILL at a random frame after its first checkpoint and resumed with
``giga resume=RUN_DIR``. Prints, per kill, the largest difference between the resumed and the
uninterrupted trajectory (the issue's goal: below 1e-6 in deterministic mode, here
``loop.asynchronous=false``), the work redone (frames between the checkpoint and the kill), and the
checkpoints' share of the baseline's wall time and their size on disk.

    python experiments/bench/bench_resume.py [--frames 80] [--every 5] [--kills 3] [override ...]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import report

DEFAULTS = ["tracker/features=sift", "depth=gt", "map=hash_lod_cpu", "loop.asynchronous=false", "eval.lpips=false",
            "output.progress=log"]


def giga(*args: str) -> list[str]:
    return [sys.executable, "-m", "giga.cli.main", *args]


def trajectory(run_dir: Path) -> np.ndarray:
    return np.loadtxt(run_dir / "trajectory.txt")


def killed_at(command: list[str], run_dir: Path, frame: int) -> tuple[int, int, int]:
    """Run ``command`` and SIGKILL it once its journal holds ``frame`` frames and a checkpoint exists;
    (frames journaled, the checkpoint's size in bytes, the frame it resumes from)."""
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    journal, checkpoint = run_dir / "frames.jsonl", run_dir / "checkpoint.pt"
    try:
        while proc.poll() is None:
            if checkpoint.is_file() and journal.is_file() and journal.read_text().count("\n") >= frame:
                break
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    import torch

    next_index = torch.load(checkpoint, weights_only=True)["next_index"]
    return journal.read_text().count("\n"), checkpoint.stat().st_size, next_index


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=80)
    parser.add_argument("--every", type=int, default=5, help="checkpoint.every_keyframes")
    parser.add_argument("--kills", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("overrides", nargs="*", help="more giga overrides (after the benchmark's own)")
    args = parser.parse_args()
    config = [*DEFAULTS, f"data.n_frames={args.frames}", f"checkpoint.every_keyframes={args.every}", *args.overrides]
    rng = random.Random(args.seed)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        whole = Path(tmp) / "whole"
        done = subprocess.run(giga(*config, f"hydra.run.dir={whole}"), capture_output=True, text=True)
        if done.returncode:
            sys.exit(f"giga failed ({done.returncode}):\n{done.stderr[-3000:]}")
        metrics = json.loads((whole / "metrics.json").read_text())
        for k in range(args.kills):
            run_dir = Path(tmp) / f"killed{k}"
            frame = rng.randrange(args.frames // 4, args.frames - 2)
            journaled, size, next_index = killed_at(giga(*config, f"hydra.run.dir={run_dir}"), run_dir, frame)
            start = time.perf_counter()
            resumed = subprocess.run(giga(f"resume={run_dir}"), capture_output=True, text=True)
            if resumed.returncode:
                sys.exit(f"giga resume failed ({resumed.returncode}):\n{resumed.stderr[-3000:]}")
            rows.append({"killed_after_frames": journaled, "resumed_from_frame": next_index,
                         "frames_redone": journaled - next_index, "checkpoint_mb": round(size / 2**20, 2),
                         "resume_wall_s": round(time.perf_counter() - start, 1),
                         "max_abs_pose_difference": float(np.abs(trajectory(run_dir) - trajectory(whole)).max()),
                         "psnr_difference_db": json.loads((run_dir / "metrics.json").read_text()).get("psnr", 0)
                         - (metrics.get("psnr") or 0)})
            print(json.dumps(rows[-1]), flush=True)
    stage = metrics.get("stage_s", {})
    report("resume", {
        "config": config, "load_average": os.getloadavg(), "baseline_wall_s": metrics.get("wall_s"),
        "n_keyframes": metrics.get("n_keyframes"), "checkpoint_s": stage.get("checkpoint"),
        "ratio_checkpoint_s_over_wall": round(stage.get("checkpoint", 0.0) / metrics["wall_s"], 4),
        "max_abs_pose_difference": max(r["max_abs_pose_difference"] for r in rows), "kills": rows})


if __name__ == "__main__":
    main()
