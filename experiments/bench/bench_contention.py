"""A torch-heavy stage beside a competing CPU-bound process: does the run slow in proportion, or collapse?

The stage is DISK+LightGlue (the default front end) on KITTI 06 frames, run in a fresh process per
setting so that OpenMP reads its environment at start. Settings: OpenMP's default wait policy (its
threads spin for a while before sleeping) against ``OMP_WAIT_POLICY=PASSIVE``, with torch's default
thread count and with one thread; each quiet and beside one busy-looping process (what another job
on a 2-core machine is). Printed per setting: wall and CPU seconds, and the ratios contended / quiet.

    python experiments/bench/bench_contention.py [--frames N]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

from _common import report

DATA = Path(os.environ.get("GIGA_TEST_DATA", Path(__file__).resolve().parents[3] / "shared" / "data"))
STAGE = """
import sys, torch
from giga.data.kitti import KittiOdometry
from giga.tracker.features.disk_lightglue import DiskLightGlue
threads = int(sys.argv[2])
if threads:
    torch.set_num_threads(threads)
frames = list(KittiOdometry(sys.argv[1], "06", end=int(sys.argv[3])))
backend = DiskLightGlue(resize_max=640)
previous = None
for frame in frames:
    features = backend.extract(frame.image)
    if previous is not None:
        backend.match(previous, features)
    previous = features
"""
SETTINGS = {  # name: (environment, torch threads; 0 = torch's default)
    "spin_default_threads": ({}, 0),
    "passive_default_threads": ({"OMP_WAIT_POLICY": "PASSIVE"}, 0),
    "spin_1_thread": ({}, 1),
    "passive_1_thread": ({"OMP_WAIT_POLICY": "PASSIVE"}, 1),
}


def run_stage(env: dict, threads: int, frames: int) -> tuple[float, float]:
    """(wall s, CPU s) of the stage in a fresh process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", STAGE, str(DATA / "kitti_odometry"), str(threads), str(frames)],
                   env={**os.environ, **env}, check=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=8)
    args = parser.parse_args()
    figures = {"frames": args.frames, "load_average_at_start": os.getloadavg()[0]}
    for name, (env, threads) in SETTINGS.items():
        quiet = run_stage(env, threads, args.frames)
        rival = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        try:
            busy = run_stage(env, threads, args.frames)
        finally:
            rival.kill()
            rival.wait()
        figures[name] = {"quiet_wall_s": round(quiet[0], 2), "quiet_cpu_s": round(quiet[1], 2),
                         "contended_wall_s": round(busy[0], 2), "contended_cpu_s": round(busy[1], 2),
                         "wall_ratio": round(busy[0] / quiet[0], 2), "cpu_ratio": round(busy[1] / quiet[1], 2)}
        print(name, figures[name], flush=True)
    report("contention", figures)


if __name__ == "__main__":
    main()
