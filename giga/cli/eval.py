"""``giga-eval``: trajectory metrics of a finished run folder, or of any estimate / ground-truth pair.

    giga-eval RUN_DIR|SWEEP_DIR [--align sim3|se3|none]
    giga-eval --est EST --gt GT --format kitti|tum [--align ...] [--est-times F --gt-times F]
    giga-eval --schema      (the JSON Schema of metrics.json)

Prints the metrics as JSON on stdout; for a sweep's folder (``giga -m``), every job's, by job name.
KITTI files pair up line by line; TUM files are associated by timestamp (evo, at most 0.01 s apart).
User errors: one line on stderr, exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from giga.cli.args import ArgumentParser
from giga.errors import GigaError

TUM_MAX_DIFF_S = 0.01


def _parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="giga-eval", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", nargs="?", help="a run folder written by giga (trajectory.txt, ...)")
    p.add_argument("--schema", action="store_true", help="print the JSON Schema of metrics.json and exit")
    p.add_argument("--est", help="estimated trajectory file")
    p.add_argument("--gt", help="ground-truth trajectory file")
    p.add_argument("--format", choices=("kitti", "tum"), help="format of --est and --gt")
    p.add_argument("--align", choices=("sim3", "se3", "none"), default="sim3", help="alignment before ATE/RPE")
    p.add_argument("--est-times", help="KITTI: timestamps of --est, one a line")
    p.add_argument("--gt-times", help="KITTI: timestamps of --gt, one a line")
    return p


def _tum_pair(est_path: str, gt_path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(timestamps [M], est [M, 4, 4], gt [M, 4, 4]) of the TUM poses evo associates by time."""
    from evo.core.sync import SyncException, associate_trajectories
    from evo.core.trajectory import PoseTrajectory3D

    from giga.eval.trajectory_io import read_trajectory

    trajs = []
    for path in (est_path, gt_path):
        stamps, poses = read_trajectory(path, "tum")
        if len(poses) == 0:
            raise ValueError(f"{path} holds no poses")
        trajs.append(PoseTrajectory3D(poses_se3=list(poses), timestamps=stamps, name=path))
    try:
        est, gt = associate_trajectories(trajs[0], trajs[1], max_diff=TUM_MAX_DIFF_S)
    except SyncException as e:
        raise ValueError(str(e)) from e
    return est.timestamps, np.stack(est.poses_se3), np.stack(gt.poses_se3)


def _kitti_pair(args: argparse.Namespace) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    from giga.eval.trajectory_io import read_trajectory

    est_stamps, est = read_trajectory(args.est, "kitti", args.est_times)
    gt_stamps, gt = read_trajectory(args.gt, "kitti", args.gt_times)
    if len(est) != len(gt):
        raise ValueError(f"KITTI files pair up line by line, but {args.est} has {len(est)} poses and "
                         f"{args.gt} has {len(gt)}")
    stamps = est_stamps if args.est_times and not args.gt_times else gt_stamps  # GT times win when both given
    return stamps, est, gt


def _evaluate(args: argparse.Namespace, parser: argparse.ArgumentParser) -> dict:
    pair_args = (args.est, args.gt, args.format)
    if args.run_dir is not None:
        if any(pair_args) or args.est_times or args.gt_times:
            parser.error("give either RUN_DIR or --est/--gt/--format, not both")
        from giga.eval.run_folder import evaluate_run, sweep_jobs

        jobs = sweep_jobs(args.run_dir)
        if jobs:
            return {job.name: evaluate_run(job, args.align) for job in jobs}
        return evaluate_run(args.run_dir, args.align)
    if not all(pair_args):
        parser.error("give RUN_DIR, or all of --est, --gt and --format")
    if args.format == "tum" and (args.est_times or args.gt_times):
        parser.error("--est-times and --gt-times apply to --format kitti only")
    from giga.eval.trajectory import evaluate_trajectory

    stamps, est, gt = _tum_pair(args.est, args.gt) if args.format == "tum" else _kitti_pair(args)
    return evaluate_trajectory(est, gt, stamps, alignment=args.align)


def main(argv: list[str] | None = None) -> int:
    """Run giga-eval with ``argv`` (default: the command line); 0 on success, 2 on a user error."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.schema:
        from giga.eval.metrics_file import json_schema

        print(json.dumps(json_schema(), indent=2))
        return 0
    try:
        metrics = _evaluate(args, parser)
    except (GigaError, ValueError) as e:
        print(f"giga-eval: error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    print(json.dumps(metrics, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
