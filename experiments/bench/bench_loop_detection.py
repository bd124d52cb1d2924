"""Loop detection's precision and recall: the shipped ``loop=dbow`` on the embedded city and on a KITTI revisit.

The city (``data=synthetic_city``, revisits from both directions) is driven with ground-truth poses and
depth, a keyframe every ``--keyframe-every`` frames, fed to the detector as a run feeds it. An accepted
loop is right when the relative pose it verified is the ground truth's within ``--max-error-m`` and
``--max-error-deg`` (what the pose graph is then given), wherever its two keyframes stand. A keyframe
*revisits* when an earlier keyframe, at least ``min_gap`` keyframes older, stands within the radius
and faces the same way (within 45 degrees); the keyframes seen from the other lane, facing the other
way, are counted apart, as ORB does not match a facade seen from its other side. Recall is counted per
revisit (a run of revisiting keyframes in a row: one loop closes it, and the detector's
non-maximum suppression allows no second one nearby) and per keyframe.

The KITTI revisit is ``giga.testing.revisit``'s (the loop tests'): KITTI 06 forward on the even frames
and back over the odd ones, with landmarks triangulated from the ground-truth poses.

    python experiments/bench/bench_loop_detection.py [--frames 8000] [--keyframe-every 14] [--hits 1 3]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from _common import report
from hydra.utils import instantiate
from omegaconf import OmegaConf

from giga.data.synthetic_city import SyntheticCity
from giga.geometry import inverse
from giga.testing import revisit
from giga.testing.configs import composed
from giga.testing.poses import pose_error
from giga.types import DepthPrediction, Keyframe, TrackResult

ROOT = Path(__file__).resolve().parents[2]
SAME_WAY_DEG = 45.0


def detector(**overrides):
    """``loop=dbow`` as it ships, in the caller (deterministic)."""
    node = composed("loop=dbow").loop
    return instantiate(OmegaConf.merge(node, {"asynchronous": False}, overrides), _convert_="all")


def city_keyframes(n_frames: int, every: int) -> list[Keyframe]:
    city = SyntheticCity(n_frames=n_frames)
    keyframes = []
    for i in range(0, len(city), every):
        frame = city.frame(i)
        depth = DepthPrediction(frame.gt_depth, source="gt")
        keyframes.append(Keyframe(len(keyframes), frame, frame.gt_pose, depth,
                                  TrackResult(frame.gt_pose, is_keyframe=True)))
    return keyframes


def revisits(poses: np.ndarray, min_gap: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """([N] bool, [N] bool): keyframes with an older one (>= min_gap before) within ``radius``, facing the
    same way; and those whose only such neighbours face the other way."""
    xyz, forward = poses[:, :3, 3], poses[:, :3, 2]
    same, other = np.zeros(len(poses), bool), np.zeros(len(poses), bool)
    for q in range(min_gap, len(poses)):
        near = np.linalg.norm(xyz[: q - min_gap + 1] - xyz[q], axis=1) < radius
        if not near.any():
            continue
        cos = forward[: q - min_gap + 1][near] @ forward[q]
        same[q] = bool((cos > np.cos(np.radians(SAME_WAY_DEG))).any())
        other[q] = not same[q]
    return same, other


def runs_of(mask: np.ndarray) -> list[range]:
    """Maximal runs of consecutive True entries."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    return [range(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def score(keyframes: list[Keyframe], loops, min_gap: int, radius: float, max_m: float, max_deg: float) -> dict:
    poses = np.stack([kf.pose for kf in keyframes])
    same, other = revisits(poses, min_gap, radius)

    def error(lp) -> tuple[float, float]:
        truth = inverse(poses[lp.match_id]) @ poses[lp.query_id]
        return pose_error(lp.match_T_query, truth)

    errors = [error(lp) for lp in loops]
    is_right = [dt <= max_m and dr <= max_deg for dt, dr in errors]
    right = [lp for lp, ok in zip(loops, is_right, strict=True) if ok]
    right_errors = np.array([e for e, ok in zip(errors, is_right, strict=True) if ok]).reshape(-1, 2)
    closed = {lp.query_id for lp in right}
    events = runs_of(same)
    found = [e for e in events if closed & set(e)]
    apart_m = [float(np.linalg.norm(poses[lp.query_id, :3, 3] - poses[lp.match_id, :3, 3])) for lp in loops]
    apart = [d for d, ok in zip(apart_m, is_right, strict=True) if ok]
    wrong = [{"query": lp.query_id, "match": lp.match_id, "error_m": round(dt, 2), "error_deg": round(dr, 2),
              "apart_m": round(d, 1)}
             for lp, (dt, dr), d, ok in zip(loops, errors, apart_m, is_right, strict=True) if not ok]
    return {"keyframes": len(keyframes), "revisiting_keyframes": int(same.sum()),
            "revisiting_the_other_way": int(other.sum()), "revisits": len(events),
            "loops_accepted": len(loops), "loops_right": len(right),
            "precision": round(len(right) / len(loops), 3) if loops else None,
            "recall_revisits": round(len(found) / len(events), 3) if events else None,
            "recall_keyframes": round(len(closed & set(np.flatnonzero(same))) / max(int(same.sum()), 1), 3),
            "right_loops_apart_m_max": round(max(apart), 1) if apart else None,
            "right_loops_worst_error_m_deg": [round(float(v), 3) for v in right_errors.max(axis=0)] if right else None,
            "wrong_loops": wrong[:10]}


def run_detector(keyframes, **overrides) -> tuple[list, float]:
    found, start = [], time.perf_counter()
    det = detector(**overrides)
    for kf in keyframes:
        found += det.add_keyframe(kf)
    found += det.drain()
    det.close()
    return found, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", default=os.environ.get("GIGA_TEST_DATA", "../shared/data"))
    parser.add_argument("--frames", type=int, default=8000)
    parser.add_argument("--keyframe-every", type=int, default=14,
                        help="frames (metres) between keyframes (dfvo keeps 12-15 m on straights)")
    parser.add_argument("--radius", type=float, default=8.0,
                        help="metres: an older keyframe within this makes a revisit (about half the spacing or more)")
    parser.add_argument("--max-error-m", type=float, default=1.0, help="a loop's pose this close to the truth is right")
    parser.add_argument("--max-error-deg", type=float, default=3.0)
    parser.add_argument("--hits", type=int, nargs="*", default=[1, 3], help="consecutive_hits values to run")
    args = parser.parse_args()

    figures = {"frames": args.frames, "keyframe_every": args.keyframe_every, "radius_m": args.radius,
               "right_within": [args.max_error_m, args.max_error_deg],
               "load_average_start": round(os.getloadavg()[0], 2)}
    keyframes = city_keyframes(args.frames, args.keyframe_every)
    min_gap = int(composed("loop=dbow").loop.min_gap)
    for hits in args.hits:
        loops, seconds = run_detector(keyframes, consecutive_hits=hits)
        found = score(keyframes, loops, min_gap, args.radius, args.max_error_m, args.max_error_deg)
        figures[f"city_hits{hits}"] = {**found, "seconds": round(seconds, 1)}
        print(f"city, consecutive_hits={hits}:", figures[f"city_hits{hits}"], flush=True)
    if (Path(args.data) / "kitti_odometry").is_dir():
        kfs = revisit.there_and_back(Path(args.data) / "kitti_odometry")
        settings = {"min_gap": 10, "nms_radius": 4}  # the test's: 51 keyframes, not thousands
        for name, extra in (("kitti_revisit_shipped", {}),
                            ("kitti_revisit_test_settings", {"orb": {"n_features": revisit.ORB.n_features},
                                                             "verify": {"min_inliers": 20}})):
            for hits in args.hits:
                loops, seconds = run_detector(kfs, consecutive_hits=hits, **settings, **extra)
                figures[f"{name}_hits{hits}"] = {**score(kfs, loops, settings["min_gap"], args.radius, args.max_error_m,
                                                       args.max_error_deg),
                                                 "seconds": round(seconds, 1)}
                print(f"{name}, consecutive_hits={hits}:", figures[f"{name}_hits{hits}"], flush=True)
    figures["load_average_end"] = round(os.getloadavg()[0], 2)
    report("loop_detection", figures)


if __name__ == "__main__":
    main()
