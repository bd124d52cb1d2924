"""KITTI drift metric: giga's vectorised version against the devkit's loops, on KITTI 00 (ORB-SLAM2).

    python experiments/bench/bench_kitti_drift.py [--data ../shared/data]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from _common import best_of, report

from giga.eval.kitti_drift import kitti_drift, kitti_drift_reference
from giga.eval.trajectory_io import read_trajectory


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--data", default=os.environ.get("GIGA_TEST_DATA", "../shared/data"))
    parser.add_argument("--frames", type=int, default=1200, help="frames for the slow reference")
    args = parser.parse_args()
    folder = Path(args.data) / "trajectories"
    _, gt = read_trajectory(folder / "KITTI_00_gt.txt", "kitti")
    _, est = read_trajectory(folder / "KITTI_00_ORB.txt", "kitti")
    n = args.frames
    fast = best_of(lambda: kitti_drift(est[:n], gt[:n]))
    slow = best_of(lambda: kitti_drift_reference(est[:n], gt[:n]), repeat=1)
    full = best_of(lambda: kitti_drift(est, gt))
    report("kitti_drift", {
        "frames": n, "vectorised_s": round(fast, 5), "devkit_loops_s": round(slow, 4),
        "speedup": round(slow / fast, 1), "full_sequence_frames": len(gt), "full_sequence_s": round(full, 5),
    })


if __name__ == "__main__":
    main()
