"""A run folder: its claim by one run, its trajectory files, and their re-evaluation.

A run folder holds ``trajectory.txt`` (TUM, every processed frame), ``trajectory_kitti.txt`` (the
same poses, KITTI), ``keyframes.txt`` (TUM, keyframes only), ``groundtruth.txt`` (TUM, the same
timestamps, when the dataset has ground truth), ``trajectory.png`` and ``metrics.json``, besides
the journal written as the run goes (``giga.eval.journal``).

A run claims its folder before any frame (``claim_run_dir``): an exclusive lock that the operating
system releases when the process ends however it ends, so a second run on the same folder is
refused while the first lives, and a folder that already holds a run is never written over.
"""

from __future__ import annotations

import fcntl
import json
import os
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from giga.atomic import replacing
from giga.errors import ConfigError, DatasetError
from giga.eval.journal import FRAMES, read_journal
from giga.eval.metrics_file import METRICS, merge_metrics, write_metrics
from giga.eval.plot import plot_trajectory
from giga.eval.trajectory import AlignmentError, align_trajectory, empty_metrics, evaluate_trajectory
from giga.eval.trajectory_io import read_trajectory, write_kitti, write_tum

TRAJECTORY = "trajectory.txt"
TRAJECTORY_KITTI = "trajectory_kitti.txt"
KEYFRAMES = "keyframes.txt"
GROUNDTRUTH = "groundtruth.txt"
PLOT = "trajectory.png"
LOCK = ".giga.lock"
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


def frame_indices(stamps: np.ndarray, query: np.ndarray, path: Path) -> np.ndarray:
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


class RunClaim:
    """The lock a run holds on its folder for as long as it lives."""

    def __init__(self, fd: int, metrics: Path, previous: bytes | None):
        self._fd: int | None = fd
        self._metrics, self._previous = metrics, previous

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor drops the lock
            self._fd = None

    def abandon(self) -> None:
        """Release a folder whose run never started (a refused resume, a logger that cannot start):
        its metrics.json goes back to what it said before the claim, or away if there was none."""
        if self._fd is None:
            return
        if self._previous is None:
            self._metrics.unlink(missing_ok=True)
        else:
            with replacing(self._metrics) as tmp:
                tmp.write_bytes(self._previous)
        self.release()


def claim_run_dir(run_dir: str | Path, resuming: bool = False) -> RunClaim:
    """Lock ``run_dir`` for this run and mark it ``running`` in metrics.json.

    Refused, with one sentence, when another live run holds the folder or when it already holds a
    run's outputs (a completed run must not be mixed with a new one, nor a crashed rerun leave an
    old ``completed`` behind), unless this run is ``resuming`` that one. Hydra's own ``.hydra/`` and
    log are not outputs.
    """
    run_dir = Path(run_dir)
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        fd = os.open(run_dir / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as e:
        raise ConfigError(f"cannot write the run folder {run_dir} ({e.strerror or e}): "
                          "give a writable hydra.run.dir") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise ConfigError(_IN_USE.format(run_dir=run_dir)) from None
    problem = None if resuming else _earlier_run(run_dir)
    if problem:
        os.close(fd)
        raise ConfigError(problem)
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    previous = (run_dir / METRICS).read_bytes() if (run_dir / METRICS).is_file() else None
    write_metrics(run_dir / METRICS, {"status": "running", "pid": os.getpid(),
                                      "started": datetime.now(timezone.utc).isoformat(timespec="seconds")})
    return RunClaim(fd, run_dir / METRICS, previous)


def fresh_run_dir(base: str) -> str:
    """``base``, or ``base-1``, ``base-2``, ... : the first that did not exist, created now (exclusively),
    so that two runs started in the same second never share a folder, not even Hydra's ``.hydra/``."""
    Path(base).parent.mkdir(parents=True, exist_ok=True)
    for n in range(1000):
        candidate = base if n == 0 else f"{base}-{n}"
        try:
            os.mkdir(candidate)
            return candidate
        except FileExistsError:
            continue
    raise ConfigError(f"{base}: a thousand runs already started in that second: give hydra.run.dir")


_IN_USE = "{run_dir} is in use by another giga run: wait for it to end or give another hydra.run.dir"


def run_dir_problem(run_dir: str | Path, resuming: bool = False) -> str | None:
    """Why a run must not start in ``run_dir`` (another run holds it, or it holds a run's outputs and
    this run is not ``resuming`` it), or None."""
    run_dir = Path(run_dir)
    if is_running(run_dir):
        return _IN_USE.format(run_dir=run_dir)
    return None if resuming else _earlier_run(run_dir)


def _earlier_run(run_dir: Path) -> str | None:
    earlier = [name for name in (METRICS, FRAMES, TRAJECTORY) if (run_dir / name).exists()]
    if earlier:
        return (f"{run_dir} already holds a run ({', '.join(earlier)}): give another hydra.run.dir, "
                "or delete the folder to run there again")
    return None


def is_run_folder(folder: str | Path) -> bool:
    """Does ``folder`` hold a giga run (finished, failed or killed)?"""
    folder = Path(folder)
    return any((folder / name).is_file() for name in (METRICS, FRAMES, TRAJECTORY))


def sweep_jobs(folder: str | Path) -> list[Path]:
    """The run folders directly inside a sweep's folder (Hydra's ``-m`` writes ``0/``, ``1/``, ...), in
    job order; [] when ``folder`` is not a sweep's."""
    folder = Path(folder)
    if not folder.is_dir() or is_run_folder(folder):
        return []
    jobs = [child for child in folder.iterdir() if child.is_dir() and is_run_folder(child)]
    return sorted(jobs, key=lambda p: (0, int(p.name), "") if p.name.isdigit() else (1, 0, p.name))


def is_running(run_dir: str | Path) -> bool:
    """Is a live run holding ``run_dir``?"""
    path = Path(run_dir) / LOCK
    if not path.is_file():
        return False
    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        return False
    except BlockingIOError:
        return True
    finally:
        os.close(fd)


def _recover_trajectories(run_dir: Path) -> bool:
    """Write the trajectory files of a run that ended before writing them, from its journal; False
    (nothing written) when the journal holds no posed frame."""
    journal = read_journal(run_dir)
    if journal is None:
        return False
    write_trajectories(run_dir, journal.timestamps, journal.poses, journal.keyframe_mask, journal.gt)
    return True


def read_run(run_dir: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
    """(timestamps [N], est [N, 4, 4], gt [N, 4, 4] or None, keyframe_mask [N] bool) of a run folder.

    A run that ended before writing its trajectory files (killed, out of memory) gets them from its
    journal first.
    """
    run_dir = Path(run_dir)
    if not (run_dir / TRAJECTORY).is_file():
        if is_running(run_dir):  # the live run writes its own trajectory files at its end
            raise DatasetError(f"{run_dir} is a run still in progress: evaluate it once it has ended")
        if not _recover_trajectories(run_dir):
            raise DatasetError(f"{run_dir} is not a run folder: {TRAJECTORY} is missing and {FRAMES} holds no pose")
    stamps, est = read_trajectory(run_dir / TRAJECTORY, "tum")
    mask = np.zeros(len(stamps), dtype=bool)
    if (run_dir / KEYFRAMES).is_file():
        kf_stamps, _ = read_trajectory(run_dir / KEYFRAMES, "tum")
        mask[frame_indices(stamps, kf_stamps, run_dir / KEYFRAMES)] = True
    gt = None
    if (run_dir / GROUNDTRUTH).is_file():
        gt_stamps, gt = read_trajectory(run_dir / GROUNDTRUTH, "tum")
        if len(gt_stamps) != len(stamps) or np.any(np.abs(gt_stamps - stamps) > STAMP_TOLERANCE_S):
            raise DatasetError(f"{run_dir / GROUNDTRUTH}: its timestamps are not those of {TRAJECTORY}")
    return stamps, est, gt, mask


def _status(run_dir: Path) -> str | None:
    try:
        return json.loads((run_dir / METRICS).read_text()).get("status")
    except (OSError, ValueError, AttributeError):
        return None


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
    if _status(run_dir) == "running":  # its process is gone (read_run refuses live runs): it never finished
        metrics.update(status="interrupted", n_frames=len(est), n_keyframes=int(mask.sum()),
                       error="the run ended before writing its outputs (killed?); its trajectory is the journal's")
    title = run_dir.name if metrics["ate_rmse_m"] is None else f"{run_dir.name}: ATE {metrics['ate_rmse_m']:.3f} m"
    xyz = shown[:, :3, 3]
    plot_trajectory(run_dir / PLOT, xyz, None if gt is None else gt[:, :3, 3], xyz[mask], title=title)
    return merge_metrics(run_dir / METRICS, metrics)


def figure_of(metrics: dict, key: str):
    """``metrics[key]`` (metrics.json's, or any nested dict's); a dotted key reaches into a group
    (``map.n_anchors``, ``stage_s.tracking``). A list (anchors per level) is whole, a group is None."""
    value = metrics
    for part in key.split("."):
        value = value.get(part) if isinstance(value, dict) else None
    return value if not isinstance(value, dict) else None
