"""How accurate are the loop edges that geometric verification accepts? Every pair of a late view
(the last fifth of the synthetic street, coming back to the start) and an early view (the first
``--early`` frames) goes through ``DBoWLoopDetector.verify_pair`` with ground-truth depth; the accepted
relative poses are compared with the ground truth. Rows: OpenCV's 8 ORB levels or giga's 3, with and
without the pose-uncertainty gate (``max_rotation_std_deg``) and the depth-edge filter.

    python experiments/loop/verify_accuracy.py [--frames 150 180] [--early 20] [--every 2]
"""

from __future__ import annotations

import argparse

import numpy as np

from giga.data.synthetic import SyntheticStreet
from giga.geometry import inverse
from giga.loop.dbow import DBoWLoopDetector
from giga.loop.structure import EDGE_DEPTH_RATIO
from giga.testing.contracts import keyframes_from
from giga.testing.poses import pose_error

VARIANTS = {  # name: (ORB levels, max_rotation_std_deg, depth-edge ratio)
    "8 levels, inlier gates only": (8, 1e9, 1e9),
    "3 levels, inlier gates only": (3, 1e9, 1e9),
    "3 levels, edge filter": (3, 1e9, EDGE_DEPTH_RATIO),
    "8 levels, edge filter, gate 0.15 deg": (8, 0.15, EDGE_DEPTH_RATIO),
    "3 levels, edge filter, gate 0.15 deg (default)": (3, 0.15, EDGE_DEPTH_RATIO),
}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--frames", type=int, nargs="+", default=[150, 180], help="lengths of the synthetic street")
    p.add_argument("--early", type=int, default=20, help="early frames each late view is verified against")
    p.add_argument("--every", type=int, default=2, help="late views: every n-th frame")
    args = p.parse_args()
    print("| street | variant | pairs accepted | median error m | 90 % | worst m | worst deg |")
    print("|---|---|---|---|---|---|---|")
    for n in args.frames:
        kfs = keyframes_from(list(SyntheticStreet(n_frames=n)))
        pairs = [(q, m) for q in range(int(0.8 * n), n, args.every) for m in range(args.early)]
        for name, (levels, gate, ratio) in VARIANTS.items():
            detector = DBoWLoopDetector(asynchronous=False, orb={"n_levels": levels},
                                        verify={"max_rotation_std_deg": gate, "edge_depth_ratio": ratio})
            errors = []
            for q, m in pairs:
                result = detector.verify_pair(kfs[q], kfs[m])
                if result.accepted:
                    truth = inverse(kfs[m].frame.gt_pose) @ kfs[q].frame.gt_pose
                    errors.append(pose_error(result.match_T_query, truth))
            e = np.array(errors).reshape(-1, 2)
            stats = (f"{np.median(e[:, 0]):.3f} | {np.percentile(e[:, 0], 90):.3f} | {e[:, 0].max():.2f} | "
                     f"{e[:, 1].max():.2f}") if len(e) else "- | - | - | -"
            print(f"| {n} frames | {name} | {len(e)} of {len(pairs)} | {stats} |", flush=True)


if __name__ == "__main__":
    main()
