"""tracker=orbslam3 beside giga's own dfvo (SIFT, depth=none) on the same real KITTI frames, in one run.

Each line: frames lost, ATE (Sim(3), all frames, as giga's pipeline reports them), frames/s; and the
ratios against dfvo. ``--pace`` sets ORB-SLAM3's pacing (1: real time, its own protocol).

    python plugins/giga-orbslam3/bench/bench_kitti.py [--sequences 06 07] [--pace 1.0 0.5]
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from giga_orbslam3.tracker import ORBSLAM3Tracker

from giga.data.kitti import KittiOdometry
from giga.testing.tracking_runs import run_tracker
from giga.tracker.dfvo.tracker import DFVOTracker
from giga.tracker.features.opencv import SIFTFeatures

DATA = Path(os.environ.get("GIGA_TEST_DATA", Path(__file__).resolve().parents[4] / "shared" / "data"))


def figures(tracker, frames) -> dict:
    try:
        run = run_tracker(tracker, frames)
    finally:
        tracker.close()
    return {"lost": int(run.lost.sum()), "ate_m": round(run.ate(), 4), "fps": round(len(frames) / run.seconds, 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequences", nargs="*", default=["06", "07"])
    parser.add_argument("--pace", nargs="*", type=float, default=[1.0, 0.5])
    args = parser.parse_args()
    results = {}
    for sequence in args.sequences:
        frames = list(KittiOdometry(DATA / "kitti_odometry", sequence))
        # conf/tracker/features/sift.yaml's settings
        base = figures(DFVOTracker(SIFTFeatures(contrast_threshold=0.04, resize_max=720)), frames)
        results[f"kitti{sequence}_dfvo_sift"] = base
        print(sequence, "dfvo", base, flush=True)
        for pace in args.pace:
            got = figures(ORBSLAM3Tracker(pace=pace), frames)
            got.update(ate_ratio=round(got["ate_m"] / base["ate_m"], 3), fps_ratio=round(got["fps"] / base["fps"], 3))
            results[f"kitti{sequence}_orbslam3_pace{pace:g}"] = got
            print(sequence, f"orbslam3 pace {pace:g}", got, flush=True)
    results["load_average"] = os.getloadavg()
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
