"""Trajectory files: KITTI (12 floats a line, row-major 3x4) and TUM (``t tx ty tz qx qy qz qw``).

Poses are ``world_T_cam`` 4x4 float64 (``giga.geometry``). A malformed line raises
``giga.errors.DatasetError`` naming the file and its 1-based line number.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from giga.atomic import replacing
from giga.errors import DatasetError

FORMATS = ("kitti", "tum")
KITTI_FRAME_PERIOD_S = 0.1  # timestamps assumed for a KITTI file read without a times file


def _rows(path: Path, width: int) -> np.ndarray:
    """[N, width] float64 of the non-empty, non-comment lines of a text file (commas or spaces)."""
    try:
        lines = path.read_text().splitlines()
    except OSError as e:
        raise DatasetError(f"cannot read trajectory file {path}: {e.strerror or e}") from e
    rows = []
    for number, line in enumerate(lines, start=1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        fields = line.replace(",", " ").split()
        try:
            values = [float(f) for f in fields]
        except ValueError:
            values = []
        if len(values) != width or not np.all(np.isfinite(values)):
            raise DatasetError(f"{path}, line {number}: expected {width} finite numbers, got {line[:80]!r}")
        rows.append(values)
    return np.asarray(rows, dtype=np.float64).reshape(-1, width)


def _read_times(path: Path, n: int) -> np.ndarray:
    times = _rows(path, 1)[:, 0]
    if len(times) != n:
        raise DatasetError(f"{path}: {len(times)} timestamps for {n} poses")
    return times


def read_trajectory(
    path: str | Path, format: str, times: str | Path | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(timestamps [N] float64 seconds, poses [N, 4, 4]) of a ``kitti`` or ``tum`` file.

    ``times`` (KITTI only): a file with one timestamp a line; without it frames are 0.1 s apart.
    A file without poses gives empty arrays.
    """
    path = Path(path)
    if format == "kitti":
        rows = _rows(path, 12)
        poses = np.tile(np.eye(4), (len(rows), 1, 1))
        poses[:, :3, :] = rows.reshape(-1, 3, 4)
        if times is not None:
            return _read_times(Path(times), len(rows)), poses
        return np.arange(len(rows)) * KITTI_FRAME_PERIOD_S, poses
    if format == "tum":
        if times is not None:
            raise ValueError("a times file applies to the kitti format only: TUM lines carry their timestamps")
        rows = _rows(path, 8)
        norms = np.linalg.norm(rows[:, 4:], axis=1)
        if np.any(norms < 1e-12):
            bad = int(np.argmax(norms < 1e-12))
            raise DatasetError(f"{path}: pose {bad + 1} has a zero quaternion")
        poses = np.tile(np.eye(4), (len(rows), 1, 1))
        poses[:, :3, :3] = Rotation.from_quat(rows[:, 4:]).as_matrix()  # scipy order: x, y, z, w
        poses[:, :3, 3] = rows[:, 1:4]
        return rows[:, 0].copy(), poses
    raise ValueError(f"unknown trajectory format {format!r}: choose one of {FORMATS}")


def _rotations(poses: np.ndarray) -> np.ndarray:
    """[N, 3, 3] rotation blocks with any Sim(3) scale divided out."""
    R = poses[:, :3, :3]
    return R / np.cbrt(np.linalg.det(R))[:, None, None]


def write_tum(path: str | Path, timestamps: np.ndarray, poses: np.ndarray) -> None:
    """Write timestamps [N] and poses [N, 4, 4] as a TUM file (Sim(3) scale dropped from rotations)."""
    poses = np.asarray(poses, dtype=np.float64)
    timestamps = np.asarray(timestamps, dtype=np.float64)
    if len(timestamps) != len(poses):
        raise ValueError(f"{len(timestamps)} timestamps for {len(poses)} poses")
    quats = Rotation.from_matrix(_rotations(poses)).as_quat()  # x, y, z, w
    table = np.column_stack([timestamps, poses[:, :3, 3], quats])
    with replacing(path) as tmp:
        np.savetxt(tmp, table, fmt="%.9f", header="timestamp tx ty tz qx qy qz qw")


def write_kitti(path: str | Path, poses: np.ndarray) -> None:
    """Write poses [N, 4, 4] as a KITTI file: the top 3x4 block, row-major, one pose a line."""
    poses = np.asarray(poses, dtype=np.float64)
    with replacing(path) as tmp:
        np.savetxt(tmp, poses[:, :3, :].reshape(len(poses), 12), fmt="%.9e")
