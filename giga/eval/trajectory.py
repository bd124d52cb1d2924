"""Trajectory accuracy of an estimate against ground truth, through evo's metrics.

``est`` and ``gt`` are [N, 4, 4] ``world_T_cam`` poses of the same N frames (row i of both is frame
i). ATE and RPE are computed on the estimate aligned to the ground truth (Umeyama, with or without
scale); the KITTI drift on the raw estimate (``giga.eval.kitti_drift``). Every value is a plain
float, or None where it cannot be computed.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from evo.core import metrics
from evo.core.geometry import GeometryException
from evo.core.trajectory import PoseTrajectory3D
from evo.core.units import Unit

from giga.eval.kitti_drift import kitti_drift

ALIGNMENTS = ("sim3", "se3", "none")
MIN_POSES = 3  # fewest poses an alignment (and so ATE) is computed from


class AlignmentError(ValueError):
    """No Umeyama alignment exists: fewer than 3 poses, or positions all on one point or line."""


def _checked(poses: np.ndarray, name: str) -> np.ndarray:
    """[N, 4, 4] float64 copy of ``poses`` whose rotation blocks are projected onto SO(3).

    That divides out a Sim(3) scale and the slight non-orthonormality that long integrated
    trajectories and text files accumulate (which evo's RPE refuses).
    """
    poses = np.array(poses, dtype=np.float64)
    if poses.ndim != 3 or poses.shape[1:] != (4, 4):
        raise ValueError(f"{name} poses must be [N, 4, 4], got {poses.shape}")
    bad = ~np.all(np.isfinite(poses), axis=(1, 2))
    if bad.any():
        raise ValueError(f"{name} poses hold non-finite values at {int(bad.sum())} frame(s), first at frame "
                         f"{int(np.argmax(bad))}: evaluate only successfully tracked frames")
    det = np.linalg.det(poses[:, :3, :3])
    if np.any(det <= 1e-12):
        raise ValueError(f"{name} poses have a degenerate rotation block at frame {int(np.argmax(det <= 1e-12))}")
    U, _, Vt = np.linalg.svd(poses[:, :3, :3])
    poses[:, :3, :3] = U @ Vt
    return poses


def _pair(est: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    est, gt = _checked(est, "estimated"), _checked(gt, "ground-truth")
    if est.shape != gt.shape:
        raise ValueError(f"estimate and ground truth differ in length: {len(est)} vs {len(gt)} poses")
    if len(est) == 0:
        raise ValueError("no poses to evaluate")
    return est, gt


def _evo(poses: np.ndarray, timestamps: np.ndarray | None = None) -> PoseTrajectory3D:
    stamps = np.arange(len(poses), dtype=np.float64) if timestamps is None else timestamps
    return PoseTrajectory3D(poses_se3=list(poses), timestamps=np.asarray(stamps, dtype=np.float64))


def _align(est: np.ndarray, gt: np.ndarray, alignment: str) -> np.ndarray:
    """align_trajectory on poses that passed ``_pair``."""
    if alignment not in ALIGNMENTS:
        raise ValueError(f"unknown alignment {alignment!r}: choose one of {ALIGNMENTS}")
    if alignment == "none":
        return est
    if len(est) < MIN_POSES:
        raise AlignmentError(f"an alignment needs at least {MIN_POSES} poses, got {len(est)}")
    traj = _evo(est)
    try:
        traj.align(_evo(gt), correct_scale=alignment == "sim3")
    except GeometryException as e:
        raise AlignmentError(f"cannot align the trajectories: {e}") from e
    return np.stack(traj.poses_se3)


def align_trajectory(est: np.ndarray, gt: np.ndarray, alignment: str = "sim3") -> np.ndarray:
    """[N, 4, 4] the estimate aligned to the ground truth ([N, 4, 4]): ``sim3``, ``se3`` or ``none``.

    Raises AlignmentError when the positions are degenerate, ValueError for bad input.
    """
    return _align(*_pair(est, gt), alignment)


def _rmse(metric: metrics.PE, gt: np.ndarray, est: np.ndarray, timestamps: np.ndarray) -> float:
    metric.process_data((_evo(gt, timestamps), _evo(est, timestamps)))
    return float(metric.get_statistic(metrics.StatisticsType.rmse))


def _ape(gt: np.ndarray, est: np.ndarray, timestamps: np.ndarray) -> float:
    return _rmse(metrics.APE(metrics.PoseRelation.translation_part), gt, est, timestamps)


def _rpe(relation: metrics.PoseRelation, gt: np.ndarray, est: np.ndarray, timestamps: np.ndarray) -> float:
    """RMSE over consecutive frame pairs (delta 1 frame)."""
    return _rmse(metrics.RPE(relation, delta=1, delta_unit=Unit.frames), gt, est, timestamps)


def empty_metrics(alignment: str, frames: int, note: str | None = None) -> dict[str, Any]:
    """The trajectory metric keys with every value None: what a run without ground truth reports."""
    return {
        "ate_rmse_m": None,
        "ate_alignment": alignment,
        "ate_frames": int(frames),
        "ate_rmse_keyframes_m": None,
        "rpe_trans_m": None,
        "rpe_rot_deg": None,
        "kitti_t_err_pct": None,
        "kitti_r_err_deg_per_100m": None,
        "eval_note": note,
    }


def evaluate_trajectory(
    est: np.ndarray,
    gt: np.ndarray,
    timestamps: np.ndarray,
    keyframe_mask: np.ndarray | None = None,
    alignment: str = "sim3",
) -> dict[str, Any]:
    """Metrics of est vs gt ([N, 4, 4] each, same frames) with timestamps [N] and keyframe_mask [N] bool.

    Keys: ``ate_rmse_m`` (APE translation RMSE after ``alignment``), ``ate_alignment``,
    ``ate_frames``, ``ate_rmse_keyframes_m`` (keyframes alone, aligned on their own), ``rpe_trans_m``
    and ``rpe_rot_deg`` (RMSE over consecutive frames, on the aligned estimate),
    ``kitti_t_err_pct`` and ``kitti_r_err_deg_per_100m`` (devkit drift, raw estimate), and
    ``eval_note`` (why a value is None, else None).
    """
    est, gt = _pair(est, gt)
    timestamps = np.asarray(timestamps, dtype=np.float64)
    if timestamps.shape != (len(est),):
        raise ValueError(f"timestamps must be [{len(est)}], got shape {timestamps.shape}")
    result = empty_metrics(alignment, len(est))
    notes = []
    try:
        aligned = _align(est, gt, alignment)
    except AlignmentError as e:
        notes.append(str(e))
    else:
        result["ate_rmse_m"] = _ape(gt, aligned, timestamps)
        if len(est) >= 2:
            result["rpe_trans_m"] = _rpe(metrics.PoseRelation.translation_part, gt, aligned, timestamps)
            result["rpe_rot_deg"] = _rpe(metrics.PoseRelation.rotation_angle_deg, gt, aligned, timestamps)
    if keyframe_mask is not None:
        mask = np.asarray(keyframe_mask, dtype=bool)
        if mask.shape != (len(est),):
            raise ValueError(f"keyframe_mask must be [{len(est)}] bool, got shape {mask.shape}")
        if mask.sum() >= MIN_POSES:
            try:
                kf_aligned = _align(est[mask], gt[mask], alignment)
                result["ate_rmse_keyframes_m"] = _ape(gt[mask], kf_aligned, timestamps[mask])
            except AlignmentError as e:
                notes.append(f"keyframes: {e}")
    result["kitti_t_err_pct"], result["kitti_r_err_deg_per_100m"] = kitti_drift(est, gt)
    result["eval_note"] = "; ".join(notes) or None
    return result
