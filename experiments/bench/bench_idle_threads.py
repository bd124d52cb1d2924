"""How OpenBLAS's idle threads wait, and what it costs the monocular tracker.

The DF-VO tracker with SIFT, the window and its smoother (``depth=none``) on KITTI 07 frames 0-159,
in a fresh process per setting (OpenBLAS reads its environment when it loads), the settings taking
turns for ``--rounds`` rounds: OpenBLAS's default (its threads spin 2^28 cycles after each call),
one BLAS thread, the shortest wait, and ``giga``'s (``giga.device.IDLE_THREADS``). Printed per
setting: frames/s and CPU seconds of each run, and the ratio of the median frames/s to the default's.

    python experiments/bench/bench_idle_threads.py [--rounds N]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

from _common import report

from giga.device import IDLE_THREADS

SETTINGS = {  # name: the environment of the run (OMP_WAIT_POLICY as giga sets it in every one)
    "openblas_default": {"OPENBLAS_THREAD_TIMEOUT": "28"},
    "one_blas_thread": {"OPENBLAS_THREAD_TIMEOUT": "28", "OPENBLAS_NUM_THREADS": "1"},
    "timeout_4": {"OPENBLAS_THREAD_TIMEOUT": "4"},
    "giga": {"OPENBLAS_THREAD_TIMEOUT": IDLE_THREADS["OPENBLAS_THREAD_TIMEOUT"]},
}
RUN = """
import json, resource, sys
sys.path.insert(0, sys.argv[1])
from bench_tracking_long import kitti, sift
from giga.testing.tracking_runs import run_tracker
from giga.tracker.dfvo.tracker import DFVOTracker
frames = kitti("07")
run = run_tracker(DFVOTracker(sift()), frames)
usage = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"fps": len(frames) / run.seconds, "cpu_s": usage.ru_utime + usage.ru_stime, "ate_m": run.ate()}))
"""


def run_once(env: dict) -> dict:
    base = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OPENBLAS_THREAD_TIMEOUT")}
    out = subprocess.run([sys.executable, "-c", RUN, os.path.dirname(os.path.abspath(__file__))],
                         env={**base, "OMP_WAIT_POLICY": IDLE_THREADS["OMP_WAIT_POLICY"], **env},
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    runs: dict[str, list[dict]] = {name: [] for name in SETTINGS}
    load = os.getloadavg()[0]
    for _ in range(args.rounds):
        for name, env in SETTINGS.items():
            runs[name].append(run_once(env))
            print(name, {k: round(v, 4) for k, v in runs[name][-1].items()}, flush=True)
    default = statistics.median(r["fps"] for r in runs["openblas_default"])
    figures = {"rounds": args.rounds, "load_average_at_start": load}
    for name, results in runs.items():
        fps = statistics.median(r["fps"] for r in results)
        figures[name] = {key: [round(r[key], digits) for r in results]
                         for key, digits in (("fps", 2), ("cpu_s", 1), ("ate_m", 4))}
        figures[name]["fps_ratio_to_default"] = round(fps / default, 3)
    figures["load_average_at_end"] = os.getloadavg()[0]
    report("idle_threads", figures)


if __name__ == "__main__":
    main()
