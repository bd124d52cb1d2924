"""Memory and time per frame along a long drive: does a run stay the size and speed it started at?

Runs ``giga`` on the embedded city drive (``data=synthetic_city``, 160x48; ``--data synthetic``: the
street, which grows with the frames and so leaves its past behind) with the map, the loop
detector and the backend on, and reads the run's ``resources.jsonl``. Per ``--chunk`` frames it
prints the peak resident memory and the wall time per frame, and the ratio of the last chunk to
the second (the first holds start-up: imports, the compile cache, the first keyframes); the issue's
goal is peak memory within 1.2x and time per frame within 1.3x over 20,000 frames. ``tracker=gt``
keeps the benchmark about the runtime rather than the tracker's drift, and the keyframe gate and
mapping steps are set so that 20,000 frames fit in about half an hour on 2 cores. A PNG of both
curves is written beside the JSON record.

    python experiments/bench/bench_long_run.py [--frames 20000] [--chunk 1000] [--data synthetic] [override ...]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from _common import report

DEFAULTS = ["data.width=160", "data.height=48", "tracker=gt", "tracker.min_translation_m=8",
            "map.iterations=1", "map.refine_iterations=0", "eval.image_metrics=false", "output.save_map=false",
            "output.progress=log"]


def chunks(lines: list[dict], chunk: int) -> list[dict]:
    """Per ``chunk`` frames: peak memory (max of the interval peaks), wall milliseconds per frame, and
    of those the milliseconds per frame in each stage of the pipeline."""
    out, previous = [], {"frames": 0, "wall_s": 0.0}
    for end in range(chunk, lines[-1]["frames"] + 1, chunk):
        inside = [line for line in lines if previous["frames"] < line["frames"] <= end]
        last = inside[-1]
        out.append({"frames": end, "peak_rss_mb": max(line["peak_rss_mb"] for line in inside),
                    "rss_mb": last["rss_mb"], "ms_per_frame": 1e3 * (last["wall_s"] - previous["wall_s"])
                    / (last["frames"] - previous["frames"]), "keyframes": last["keyframes"],
                    "anchors": last.get("n_anchors"), "on_disk": last.get("n_anchors_on_disk"),
                    "stage_ms_per_frame": _stage_ms(previous.get("stage_s", {}), last.get("stage_s", {}),
                                                    last["frames"] - previous["frames"])})
        previous = last
    return out


def _stage_ms(before: dict, after: dict, n_frames: int) -> dict:
    return {k: round(1e3 * (v - before.get(k, 0.0)) / n_frames, 2) for k, v in after.items()
            if v - before.get(k, 0.0) > 0}


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [r["frames"] for r in rows]
    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    a.plot(x, [r["peak_rss_mb"] for r in rows], "o-")
    a.set_ylabel("peak RSS per chunk (MB)")
    b.plot(x, [r["ms_per_frame"] for r in rows], "o-", color="tab:orange")
    b.set_ylabel("ms per frame")
    b.set_xlabel("frames")
    a.set_ylim(bottom=0)
    b.set_ylim(bottom=0)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=20000)
    parser.add_argument("--chunk", type=int, default=1000)
    parser.add_argument("--data", default="synthetic_city", help="the embedded drive: synthetic_city (a 300 m "
                        "city driven round and round) or synthetic (a street that grows with the frames)")
    parser.add_argument("overrides", nargs="*", help="more giga overrides (after the benchmark's own)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        command = [sys.executable, "-m", "giga.cli.main", f"data={args.data}", *DEFAULTS,
                   f"data.n_frames={args.frames}", f"output.resources_every={min(100, args.chunk)}", *args.overrides,
                   f"hydra.run.dir={run_dir}"]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode:
            sys.exit(f"giga failed ({done.returncode}):\n{done.stderr[-3000:]}")
        lines = [json.loads(line) for line in (run_dir / "resources.jsonl").read_text().splitlines()]
        metrics = json.loads((run_dir / "metrics.json").read_text())
    rows = chunks(lines, args.chunk)
    for r in rows:
        print(f"{r['frames']:>6} frames  peak {r['peak_rss_mb']:7.1f} MB  {r['ms_per_frame']:6.1f} ms/frame  "
              f"{r['keyframes']:>5} keyframes  {r['anchors']} anchors"
              + ("" if r["on_disk"] is None else f" ({r['on_disk']} on disk)")
              + "  " + " ".join(f"{k} {v:.1f}" for k, v in r["stage_ms_per_frame"].items()))
    second, last = rows[min(1, len(rows) - 1)], rows[-1]
    out = Path(__file__).parent / "results"
    out.mkdir(exist_ok=True)
    plot(rows, out / "long_run.png")
    report("long_run", {
        "frames": args.frames, "data": args.data, "overrides": DEFAULTS + args.overrides,
        "load_average": os.getloadavg(),
        "ratio_peak_memory_last_over_second_chunk": round(last["peak_rss_mb"] / second["peak_rss_mb"], 3),
        "ratio_ms_per_frame_last_over_second_chunk": round(last["ms_per_frame"] / second["ms_per_frame"], 3),
        "ate_rmse_m": metrics.get("ate_rmse"), "n_keyframes": metrics.get("n_keyframes"),
        "n_loops": metrics.get("n_loops"), "wall_s": metrics.get("wall_s"), "stage_s": metrics.get("stage_s"),
        "chunks": [{k: (round(v, 2) if isinstance(v, float) else v) for k, v in r.items()} for r in rows],
        "plot": str(out / "long_run.png")})


if __name__ == "__main__":
    main()
