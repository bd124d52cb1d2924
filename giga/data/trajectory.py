"""Ground-truth trajectories: poses from quaternions, and matching them to image timestamps.

Datasets sample ground truth on their own clock (motion capture, GNSS keyframes); the loaders either
take the nearest sample (TUM) or interpolate (EuRoC, 4Seasons), dropping frames the GT cannot cover.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from giga.errors import DatasetError
from giga.geometry import invalid_poses, pose_problem


def check_poses(poses: np.ndarray, path: Path, lines: np.ndarray | None = None) -> np.ndarray:
    """``poses`` [N, 4, 4] when every one is a finite rigid pose (orthonormal rotation within
    ``giga.geometry.ROTATION_TOLERANCE``, det 1); else DatasetError naming ``path`` and the 1-based
    line of the first bad one (``lines`` [N], default 1..N)."""
    bad = np.flatnonzero(invalid_poses(poses))
    if len(bad):
        i = int(bad[0])
        line = int(lines[i]) if lines is not None else i + 1
        raise DatasetError(f"{path} line {line}: {pose_problem(poses[i])}; fix or remove that line")
    return poses


def poses_from_quaternions(translations: np.ndarray, quats_xyzw: np.ndarray, path: Path,
                           lines: np.ndarray | None = None) -> np.ndarray:
    """[N, 4, 4] poses from translations [N, 3] and unit quaternions [N, 4] (x, y, z, w), checked by
    ``check_poses``; ``lines`` [N] are the rows' 1-based line numbers in ``path`` (default 1..N)."""
    lines = np.arange(1, len(translations) + 1) if lines is None else np.asarray(lines)
    norms = np.linalg.norm(quats_xyzw, axis=1)
    bad = np.flatnonzero(~(np.isfinite(norms) & (norms > 1e-9)))
    if len(bad):
        raise DatasetError(f"{path} line {lines[bad[0]]}: the quaternion is zero or non-finite; fix or remove "
                           "that line (every pose needs a rotation)")
    poses = np.tile(np.eye(4), (len(translations), 1, 1))
    poses[:, :3, :3] = Rotation.from_quat(quats_xyzw).as_matrix()
    poses[:, :3, 3] = translations
    return check_poses(poses, path, lines)


def nearest(times: np.ndarray, ref_times: np.ndarray, max_dt: float) -> np.ndarray:
    """Index into ``ref_times`` of the sample nearest each time, -1 where none is within ``max_dt``."""
    if len(ref_times) == 0:
        return np.full(len(times), -1)
    order = np.argsort(ref_times, kind="stable")
    ref = ref_times[order]
    right = np.searchsorted(ref, times).clip(0, len(ref) - 1)
    left = (right - 1).clip(0)
    idx = np.where(np.abs(ref[left] - times) <= np.abs(ref[right] - times), left, right)
    return np.where(np.abs(ref[idx] - times) <= max_dt, order[idx], -1)


def interpolate_poses(times: np.ndarray, ref_times: np.ndarray, ref_poses: np.ndarray,
                      path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Poses at ``times`` (slerp on rotation, linear on translation) and the mask of times inside the GT span."""
    order = np.argsort(ref_times, kind="stable")
    ref_times, unique = np.unique(ref_times[order], return_index=True)
    ref_poses = ref_poses[order][unique]
    if len(ref_times) < 2:
        raise DatasetError(f"ground truth {path} has fewer than two distinct timestamps: nothing to interpolate")
    inside = (times >= ref_times[0]) & (times <= ref_times[-1])
    t = times[inside]
    poses = np.tile(np.eye(4), (len(t), 1, 1))
    poses[:, :3, :3] = Slerp(ref_times, Rotation.from_matrix(ref_poses[:, :3, :3]))(t).as_matrix()
    for axis in range(3):
        poses[:, axis, 3] = np.interp(t, ref_times, ref_poses[:, axis, 3])
    return poses, inside
