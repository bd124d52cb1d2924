"""The map beside tracking, quiet and beside a competing process: the no-argument run, end to end.

Runs ``giga`` (the no-argument run, or the overrides given) in fresh processes, one after another:
the map in the caller (``pipeline.map_asynchronous=false``, the baseline), the map on its own thread
(``true``), and each beside one busy-looping process (another job on the same cores). Printed per
run: wall and CPU seconds of giga's process (user + system; the competing process not counted),
the stages from metrics.json, how long the map took to catch up after the last frame, how long the
process took to end after its last output; then the ratios between the runs of this benchmark run.

    python experiments/bench/bench_concurrency.py [--runs inline threaded ...] [override ...]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import report

RUNS = {  # name: (overrides, with a competing process)
    "inline": (["pipeline.map_asynchronous=false"], False),
    "threaded": (["pipeline.map_asynchronous=true"], False),
    "inline_contended": (["pipeline.map_asynchronous=false"], True),
    "threaded_contended": (["pipeline.map_asynchronous=true"], True),
}
RATIOS = {  # name: (numerator run, denominator run, figure)
    "inline_over_threaded_wall": ("inline", "threaded", "wall_s"),
    "inline_contended_over_quiet_wall": ("inline_contended", "inline", "wall_s"),
    "inline_contended_over_quiet_cpu": ("inline_contended", "inline", "cpu_s"),
    "threaded_contended_over_quiet_wall": ("threaded_contended", "threaded", "wall_s"),
    "threaded_contended_over_quiet_cpu": ("threaded_contended", "threaded", "cpu_s"),
}


def run_giga(run_dir: Path, overrides: list[str], contended: bool) -> dict:
    rival = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if contended else None
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    try:
        subprocess.run([sys.executable, "-m", "giga.cli.main", *overrides, f"hydra.run.dir={run_dir}",
                        "output.progress=log"], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        ended = time.time()
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)  # before the rival is reaped and counted
    finally:
        if rival is not None:
            rival.kill()
            rival.wait()
    metrics = json.loads((run_dir / "metrics.json").read_text())
    return {
        "wall_s": round(wall, 1),
        "cpu_s": round((after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), 1),
        "tracker": metrics["components"]["tracker"],  # with DISK+LightGlue's precision path
        "stage_s": metrics["stage_s"],
        "map_catch_up_s": metrics["stage_s"].get("map_catch_up"),
        "exit_after_last_output_s": round(ended - (run_dir / "metrics.json").stat().st_mtime, 2),
        "ate_rmse_m": metrics.get("ate_rmse_m"),
        "psnr": metrics.get("psnr"),
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", nargs="+", choices=list(RUNS), default=list(RUNS))
    parser.add_argument("overrides", nargs="*", help="giga overrides for every run (default: none)")
    args = parser.parse_args()
    figures: dict = {"overrides": args.overrides, "load_average_at_start": os.getloadavg()[0]}
    with tempfile.TemporaryDirectory(prefix="giga-bench-concurrency-") as tmp:
        for name in args.runs:
            extra, contended = RUNS[name]
            figures[name] = run_giga(Path(tmp) / name, [*args.overrides, *extra], contended)
            print(name, figures[name], flush=True)
    figures["ratios"] = {name: round(figures[a][key] / figures[b][key], 3)
                         for name, (a, b, key) in RATIOS.items() if a in figures and b in figures}
    report("concurrency", figures)


if __name__ == "__main__":
    main()
