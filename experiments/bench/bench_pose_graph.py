"""Sim(3) pose graph: giga's own LM (``backend=sim3``) against gtsam (``backend=gtsam``) on the
drifting KITTI 00 graph (every ground-truth pose a keyframe, loop edges at the true revisits).

    python experiments/bench/bench_pose_graph.py [--data ../shared/data] [--repeat 5]

Both solvers get the same graph, the same start, the backends' default sigmas and the same LM
settings (30 iterations at most, lambda from 1e-6 halved/doubled, stop below a 1e-6 relative cost
decrease). Final costs are evaluated by the same function for both.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
from _common import best_of, report

from giga.backend import gtsam_graph, pose_graph
from giga.eval.trajectory import evaluate_trajectory
from giga.eval.trajectory_io import read_trajectory
from giga.testing.drift import drifting_graph, revisits


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--data", default=os.environ.get("GIGA_TEST_DATA", "../shared/data"))
    parser.add_argument("--repeat", type=int, default=5, help="best of this many timed solves each")
    args = parser.parse_args()
    _, gt = read_trajectory(Path(args.data) / "trajectories" / "KITTI_00_gt.txt", "kitti")
    initial, edges = drifting_graph(gt, revisits(gt))
    stamps = np.arange(len(gt)) * 0.1
    ate_before = evaluate_trajectory(initial, gt, stamps)["ate_rmse_m"]
    figures = {"keyframes": len(gt), "edges": len(edges.i), "loop_edges": len(edges.i) - (len(gt) - 1),
               "load_average_before": os.getloadavg()[0], "ate_before_m": round(ate_before, 4)}
    solved = {}
    for name, solve in (("sim3", pose_graph.optimize), ("gtsam", gtsam_graph.optimize)):
        seconds = best_of(lambda solve=solve: solve(initial, edges), repeat=args.repeat)
        poses, run = solve(initial, edges)
        solved[name] = poses
        figures[name] = {
            "seconds": round(seconds, 4), "iterations": run.iterations,
            "cost_before": round(pose_graph.cost(initial, edges), 3),
            "cost_after": round(pose_graph.cost(poses, edges), 6),
            "ate_after_m": round(evaluate_trajectory(poses, gt, stamps)["ate_rmse_m"], 4),
        }
    # gtsam's share spent turning the numpy graph into gtsam objects (in its time above)
    figures["gtsam"]["graph_building_seconds"] = round(
        best_of(lambda: gtsam_graph.build_graph(initial, edges), repeat=args.repeat), 4)
    figures["sim3_over_gtsam_time"] = round(figures["sim3"]["seconds"] / figures["gtsam"]["seconds"], 3)
    gap = np.linalg.norm(solved["sim3"][:, :3, 3] - solved["gtsam"][:, :3, 3], axis=1)
    figures["max_position_difference_m"] = float(f"{gap.max():.3g}")
    figures["load_average_after"] = os.getloadavg()[0]
    report("pose_graph", figures)


if __name__ == "__main__":
    main()
