"""The trajectory files of a run folder, written by the live run and read back for re-evaluation.

A run folder holds ``trajectory.txt`` (TUM, every processed frame), ``trajectory_kitti.txt`` (the
same poses, KITTI), ``keyframes.txt`` (TUM, keyframes only), ``groundtruth.txt`` (TUM, the same
timestamps, when the dataset has ground truth), ``trajectory.png`` and ``metrics.json``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from giga.errors import DatasetError
from giga.eval.plot import plot_trajectory
from giga.eval.trajectory import AlignmentError, align_trajectory, empty_metrics, evaluate_trajectory
from giga.eval.trajectory_io import read_trajectory, write_kitti, write_tum

TRAJECTORY = "trajectory.txt"
TRAJECTORY_KITTI = "trajectory_kitti.txt"
KEYFRAMES = "keyframes.txt"
GROUNDTRUTH = "groundtruth.txt"
PLOT = "trajectory.png"
METRICS = "metrics.json"
STAMP_TOLERANCE_S = 1e-6  # timestamps closer than this are the same frame


def write_trajectories(
    run_dir: str | Path,
    timestamps: np.ndarray,
    poses: np.ndarray,
    keyframe_mask: np.ndarray,
    gt_poses: np.ndarray | None = None,
) -> None:
    """Write the trajectory files of timestamps [N], poses [N, 4, 4], keyframe_mask [N] bool and
    gt_poses [N, 4, 4] (optional) into ``run_dir``."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    timestamps, poses = np.asarray(timestamps, dtype=np.float64), np.asarray(poses, dtype=np.float64)
    mask = np.asarray(keyframe_mask, dtype=bool)
    if not (len(timestamps) == len(poses) == len(mask)) or (gt_poses is not None and len(gt_poses) != len(poses)):
        raise ValueError("timestamps, poses, keyframe_mask and gt_poses must have one entry per frame")
    write_tum(run_dir / TRAJECTORY, timestamps, poses)
    write_kitti(run_dir / TRAJECTORY_KITTI, poses)
    write_tum(run_dir / KEYFRAMES, timestamps[mask], poses[mask])
    if gt_poses is not None:
        write_tum(run_dir / GROUNDTRUTH, timestamps, gt_poses)


def _frame_indices(stamps: np.ndarray, query: np.ndarray, path: Path) -> np.ndarray:
    """Index into ``stamps`` [N] of each of ``query`` [K]; DatasetError when one has no match."""
    order = np.argsort(stamps)
    sorted_stamps = stamps[order]
    right = np.clip(np.searchsorted(sorted_stamps, query), 0, len(stamps) - 1)
    left = np.maximum(right - 1, 0)
    nearest = np.where(np.abs(sorted_stamps[left] - query) <= np.abs(sorted_stamps[right] - query), left, right)
    missing = np.abs(sorted_stamps[nearest] - query) > STAMP_TOLERANCE_S
    if missing.any():
        raise DatasetError(f"{path}: timestamp {query[np.argmax(missing)]:.9f} is not a frame of {TRAJECTORY}")
    return order[nearest]


def read_run(run_dir: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
    """(timestamps [N], est [N, 4, 4], gt [N, 4, 4] or None, keyframe_mask [N] bool) of a run folder."""
    run_dir = Path(run_dir)
    if not (run_dir / TRAJECTORY).is_file():
        raise DatasetError(f"{run_dir} is not a run folder: {TRAJECTORY} is missing")
    stamps, est = read_trajectory(run_dir / TRAJECTORY, "tum")
    mask = np.zeros(len(stamps), dtype=bool)
    if (run_dir / KEYFRAMES).is_file():
        kf_stamps, _ = read_trajectory(run_dir / KEYFRAMES, "tum")
        mask[_frame_indices(stamps, kf_stamps, run_dir / KEYFRAMES)] = True
    gt = None
    if (run_dir / GROUNDTRUTH).is_file():
        gt_stamps, gt = read_trajectory(run_dir / GROUNDTRUTH, "tum")
        if len(gt_stamps) != len(stamps) or np.any(np.abs(gt_stamps - stamps) > STAMP_TOLERANCE_S):
            raise DatasetError(f"{run_dir / GROUNDTRUTH}: its timestamps are not those of {TRAJECTORY}")
    return stamps, est, gt, mask


def write_json(path: str | Path, values: dict[str, Any]) -> None:
    """Write ``values`` as JSON through a temporary file and ``os.replace``, so that a run killed
    mid-write leaves the previous file whole rather than half of the new one."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(values, indent=2) + "\n")
    os.replace(tmp, path)


def _merge_metrics(path: Path, values: dict[str, Any]) -> dict[str, Any]:
    """Update ``metrics.json`` with ``values``, keeping its other keys; return the merged metrics."""
    merged: dict[str, Any] = {}
    if path.is_file():
        try:
            merged = json.loads(path.read_text())
        except json.JSONDecodeError as e:
            raise DatasetError(f"{path} is not valid JSON ({e}): remove or repair it") from e
    merged.update(values)
    write_json(path, merged)
    return merged


def evaluate_run(run_dir: str | Path, alignment: str = "sim3") -> dict[str, Any]:
    """Recompute the trajectory metrics of a run folder, rewrite its plot, merge them into its
    ``metrics.json`` (``giga.eval.trajectory.evaluate_trajectory`` keys), and return the merged file."""
    run_dir = Path(run_dir)
    stamps, est, gt, mask = read_run(run_dir)
    if gt is None:
        metrics = empty_metrics(alignment, len(est), f"no ground truth: {GROUNDTRUTH} is absent from the run folder")
        shown = est
    else:
        metrics = evaluate_trajectory(est, gt, stamps, mask, alignment)
        try:
            shown = align_trajectory(est, gt, alignment)
        except AlignmentError:
            shown = est
    title = run_dir.name if metrics["ate_rmse_m"] is None else f"{run_dir.name}: ATE {metrics['ate_rmse_m']:.3f} m"
    xyz = shown[:, :3, 3]
    plot_trajectory(run_dir / PLOT, xyz, None if gt is None else gt[:, :3, 3], xyz[mask], title=title)
    return _merge_metrics(run_dir / METRICS, metrics)
