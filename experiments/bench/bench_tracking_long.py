"""The DF-VO tracker (``depth=none``) on real drives and on hard sequences made from them.

KITTI 07 frames 0-159 and KITTI 06 frames 0-50 with SIFT and DISK+LightGlue (DISK with
``mixed_precision`` forced on and off: the AMX and the non-AMX path); KITTI 06 with a 30-frame stop,
six black frames (and three white after them), three dropped frames, an exposure jump and a short
reversal inserted at frame 25; the synthetic street at walking speed and 30 frames/s. Each line:
ATE (Sim(3), over the real frames: an inserted blank frame has no true pose), lost / predicted
frames, frames until re-acquisition, frames/s.
The window's cost: SIFT on KITTI 07 with the bundle-adjustment window on, on without its smoother
of the frames between window keyframes, and off, in the same run.

    python experiments/bench/bench_tracking_long.py [--only NAME ...] [--skip-disk] [--tracker JSON]

``--tracker '{"window": {"focal_sigma": 0}}'`` runs every scenario with those tracker settings
(nested as in ``conf/tracker/dfvo.yaml``), to measure one option's effect against the defaults.
The threads wait as in ``giga`` (``giga.device.IDLE_THREADS``); ``OPENBLAS_THREAD_TIMEOUT=28`` in
the environment measures OpenBLAS's own default.
"""

# ruff: noqa: E402 (the threading policy is set before numpy loads)
from __future__ import annotations

from giga.device import sleeping_idle_threads

sleeping_idle_threads()

import argparse
import json
import os
from pathlib import Path

from _common import report

from giga.data.kitti import KittiOdometry
from giga.data.synthetic import SyntheticStreet
from giga.testing import sequences
from giga.testing.tracking_runs import run_tracker
from giga.tracker.dfvo.tracker import DFVOTracker
from giga.tracker.features.disk_lightglue import DiskLightGlue
from giga.tracker.features.opencv import SIFTFeatures

DATA = Path(os.environ.get("GIGA_TEST_DATA", Path(__file__).resolve().parents[3] / "shared" / "data"))
AT = 25  # where the derived sequences put their event


def kitti(sequence: str) -> list:
    return list(KittiOdometry(DATA / "kitti_odometry", sequence))


def sift() -> SIFTFeatures:
    return SIFTFeatures(contrast_threshold=0.04, resize_max=720)  # conf/tracker/features/sift.yaml


def disk(mixed: bool) -> DiskLightGlue:
    return DiskLightGlue(mixed_precision=mixed)  # the defaults of conf/tracker/features/disk_lightglue.yaml


def scenarios(skip_disk: bool):
    k06, k07 = kitti("06"), kitti("07")
    yield "kitti07_sift", sift, k07, {}
    yield "kitti06_sift", sift, k06, {}
    if not skip_disk:
        for mixed in (False, True):
            yield f"kitti06_disk_mixed_{str(mixed).lower()}", lambda m=mixed: disk(m), k06, {}
            yield f"kitti07_disk_mixed_{str(mixed).lower()}", lambda m=mixed: disk(m), k07, {}
    yield "kitti06_stop30", sift, sequences.with_stop(k06, AT, 30), {"stop": (AT, AT + 31)}
    yield "kitti06_black6", sift, sequences.with_blank(k06, AT, 6), {"inserted": range(AT, AT + 6)}
    yield "kitti06_black6_white3", sift, sequences.with_blank(sequences.with_blank(k06, AT, 3, 255), AT, 6), \
        {"inserted": range(AT, AT + 9)}
    yield "kitti06_dropped3", sift, sequences.with_dropped(k06, AT, 3), {}
    yield "kitti06_exposure1.6", sift, sequences.with_exposure(k06, AT, 1.6), {}
    yield "kitti06_reversal5", sift, sequences.with_reversal(k06, AT, 5), {}
    walk = list(SyntheticStreet(n_frames=3000, step_m=0.047, end=300))  # 1.4 m/s at 30 frames/s
    yield "synthetic_walking", sift, sequences.renumber(walk, 1 / 30), {"path": True}


def figures(name, make_features, frames, extra, tracker: dict, window=None) -> dict:
    kw = {**tracker, "window": {**tracker.get("window", {}), **(window or {})}}
    run = run_tracker(DFVOTracker(make_features(), **kw), frames)
    out = {"frames": len(frames), "ate_m": round(run.ate(), 4), "n_lost": int(run.lost.sum()),
           "n_predicted": int(run.predicted.sum()), "all_finite": run.all_finite(),
           "fps": round(len(frames) / run.seconds, 2)}
    if "stop" in extra:
        out["stop_largest_move_m"] = round(run.largest_move_m(slice(*extra["stop"])), 4)
    if "inserted" in extra:  # scored on the real frames; the blank ones have no true pose
        out["ate_m"] = round(run.ate_without(extra["inserted"]), 4)
        out["reacquired_after_frames"] = run.reacquired_within(extra["inserted"].stop)
    if "path" in extra:
        path = run.path_m()
        out["path_m"], out["ate_pct_of_path"] = round(path, 2), round(100 * run.ate() / path, 3)
    print(name, out, flush=True)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", help="run only these scenarios")
    parser.add_argument("--skip-disk", action="store_true", help="leave out DISK+LightGlue (minutes on 2 cores)")
    parser.add_argument("--tracker", type=json.loads, default={}, help="tracker settings for every scenario (JSON)")
    args = parser.parse_args()
    results = {}
    for name, make, frames, extra in scenarios(args.skip_disk):
        if args.only and name not in args.only:
            continue
        results[name] = figures(name, make, frames, extra, args.tracker)
    if not args.only or "window_cost" in args.only:
        k07 = kitti("07")
        on = figures("kitti07_sift_window_on", sift, k07, {}, args.tracker)
        unsmoothed = figures("kitti07_sift_window_on_smoothing_off", sift, k07, {}, args.tracker, {"smoothing": 0})
        off = figures("kitti07_sift_window_off", sift, k07, {}, args.tracker, {"size": 0})
        results["window_cost"] = {"fps_on": on["fps"], "fps_on_smoothing_off": unsmoothed["fps"], "fps_off": off["fps"],
                                  "ratio": round(on["fps"] / off["fps"], 3),
                                  "ratio_smoothing": round(on["fps"] / unsmoothed["fps"], 3),
                                  "ate_on": on["ate_m"], "ate_on_smoothing_off": unsmoothed["ate_m"],
                                  "ate_off": off["ate_m"]}
    results["tracker"], results["load_average"] = args.tracker, os.getloadavg()
    report("tracking_long", results)


if __name__ == "__main__":
    main()
