"""What a checkpoint of a long run costs: the run's frames saved one object each, against as columns.

A checkpoint holds every frame processed so far, so its cost grows with the run. This times
``save_checkpoint`` of ``--frames`` frame records (a pose, ground truth and a tracker's diagnostics
each) written as a list of ``FrameRecord``s (how checkpoints stored them before) and as
``FrameRecord.columns`` (how they are stored now), and the Python memory the encoding allocates
at its peak (tracemalloc), and prints the ratios.

    python experiments/bench/bench_checkpoint.py [--frames 20000]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import tracemalloc
from pathlib import Path

import numpy as np
from _common import best_of, report

from giga.checkpoint import encode, save_checkpoint
from giga.pipeline import FrameRecord


def frames(n: int) -> list[FrameRecord]:
    rng = np.random.default_rng(0)
    return [FrameRecord(i, 0.1 * i, i // 6, i % 6 == 0, np.eye(4) + 1e-3 * rng.normal(size=(4, 4)), np.eye(4), False,
                        {"model": "E", "n_matches": int(rng.integers(200, 900)), "n_inliers": 300,
                         "parallax_px": float(rng.random() * 20), "scale": 1.0, "flow_px": 3.5},
                        f"image_0/{i:06d}.png") for i in range(n)]


def encoding_peak_mb(tree) -> float:
    tracemalloc.start()
    encode(tree)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 1e6


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=20000)
    args = parser.parse_args()
    records = frames(args.frames)
    layouts = {"objects": {"frames": records}, "columns": {"frames": FrameRecord.columns(records)}}
    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, tree in layouts.items():
            path = Path(tmp) / f"{name}.pt"
            seconds = best_of(lambda tree=tree, path=path: save_checkpoint(path, tree), repeat=3)
            figures[name] = {"save_s": round(seconds, 3), "file_mb": round(path.stat().st_size / 1e6, 2),
                             "encoding_peak_mb": round(encoding_peak_mb(tree), 1)}
    report("checkpoint", {
        "frames": args.frames, "load_average": os.getloadavg(), **figures,
        "ratio_save_time_objects_over_columns": round(figures["objects"]["save_s"] / figures["columns"]["save_s"], 2),
        "ratio_encoding_memory_objects_over_columns": round(
            figures["objects"]["encoding_peak_mb"] / figures["columns"]["encoding_peak_mb"], 2)})


if __name__ == "__main__":
    main()
