"""What the checkpoints of a long run cost as it grows: its two longest lists, saved whole at every
checkpoint against only what each checkpoint adds.

A run checkpoints every ``--every`` keyframes, and every checkpoint holds every frame record and
every loop-database entry so far. This grows both lists as the 20,000-frame city drive does
(``--keyframes`` keyframes, ``--frames-per-keyframe`` frames each; real ``dbow`` entries of the
embedded street's keyframes, repeated) and saves them at each checkpoint two ways, one after the
other in the same process: whole (a fresh ``save_checkpoint`` each time, the frames as columns of
arrays, as checkpoints stored them before) and by one run's ``CheckpointWriter`` with both lists
``Appended`` (each item written once, in the part file of the first checkpoint that holds it).
Prints the total time of all checkpoints and the last one's, and the ratios.

    python experiments/bench/bench_checkpoint.py [--keyframes 3200] [--every 25] [--frames-per-keyframe 6]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import report

from giga.checkpoint import Appended, CheckpointWriter, save_checkpoint
from giga.data.synthetic import SyntheticStreet
from giga.loop.dbow import DBoWLoopDetector
from giga.pipeline import FrameRecord
from giga.testing.contracts import keyframes_from


def frame_records(n: int) -> list[FrameRecord]:
    rng = np.random.default_rng(0)
    return [FrameRecord(i, 0.1 * i, i // 6, i % 6 == 0, np.eye(4) + 1e-3 * rng.normal(size=(4, 4)), np.eye(4), False,
                        {"model": "E", "n_matches": int(rng.integers(200, 900)), "n_inliers": 300,
                         "parallax_px": float(rng.random() * 20), "scale": 1.0, "flow_px": 3.5},
                        f"image_0/{i:06d}.png") for i in range(n)]


def as_columns(frames: list[FrameRecord]) -> dict:
    """The frames as the checkpoints before stored them: one array per field."""
    return {"index": np.array([r.index for r in frames], np.int64),
            "timestamp": np.array([r.timestamp for r in frames], np.float64),
            "keyframe_id": np.array([r.keyframe_id for r in frames], np.int64),
            "is_keyframe": np.array([r.is_keyframe for r in frames], bool),
            "ref_T_cam": np.array([r.ref_T_cam for r in frames], np.float64).reshape(-1, 4, 4),
            "gt_pose": np.array([r.gt_pose for r in frames], np.float64).reshape(-1, 4, 4),
            "tracking_lost": np.array([r.tracking_lost for r in frames], bool),
            "diagnostics": [r.diagnostics for r in frames], "source": [r.source for r in frames]}


def loop_entries(n: int) -> list:
    """``n`` entries of a ``dbow`` database: the street's 50 keyframes' real entries, repeated."""
    loop = DBoWLoopDetector(asynchronous=False)
    for kf in keyframes_from(list(SyntheticStreet()), step=3):
        loop.add_keyframe(kf)
    made = list(loop._entries)
    return [dataclasses.replace(made[i % len(made)], id=i) for i in range(n)]


def checkpoints(frames: list, entries: list, every: int, per_keyframe: int, save) -> list[float]:
    """Seconds of each checkpoint of a run growing to ``len(entries)`` keyframes."""
    times = []
    for keyframes in range(every, len(entries) + 1, every):
        start = time.perf_counter()
        save(frames[:keyframes * per_keyframe], entries[:keyframes])
        times.append(time.perf_counter() - start)
    return times


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--keyframes", type=int, default=3200)
    parser.add_argument("--every", type=int, default=25)
    parser.add_argument("--frames-per-keyframe", type=int, default=6)
    args = parser.parse_args()
    entries = loop_entries(args.keyframes)
    frames = frame_records(args.keyframes * args.frames_per_keyframe)
    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        writer = CheckpointWriter(Path(tmp) / "appended.pt")
        ways = {"whole": lambda f, e: save_checkpoint(Path(tmp) / "whole.pt", {"frames": as_columns(f), "loop": e}),
                "appended": lambda f, e: writer.save({"frames": Appended(f), "loop": Appended(e)})}
        for name, save in ways.items():
            times = checkpoints(frames, entries, args.every, args.frames_per_keyframe, save)
            figures[name] = {"checkpoints": len(times), "total_s": round(sum(times), 2), "last_s": round(times[-1], 3)}
    report("checkpoint", {
        "keyframes": args.keyframes, "frames": len(frames), "every": args.every, "load_average": os.getloadavg(),
        **figures,
        "ratio_total_whole_over_appended": round(figures["whole"]["total_s"] / figures["appended"]["total_s"], 2),
        "ratio_last_whole_over_appended": round(figures["whole"]["last_s"] / figures["appended"]["last_s"], 2)})


if __name__ == "__main__":
    main()
