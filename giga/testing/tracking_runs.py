"""Run a tracker over frames through the pipeline, and score the run: ATE, losses, re-acquisition, stops.

Shared by the tracking tests and ``experiments/bench/bench_tracking_long.py``, so that a test's
bound and the benchmark's figure are the same computation.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from giga.eval.trajectory import evaluate_trajectory
from giga.interfaces import Tracker
from giga.pipeline import Components, Pipeline
from giga.types import Frame


@dataclass(frozen=True)
class TrackingRun:
    poses: np.ndarray  # [N, 4, 4] world_T_cam as the tracker returned them
    gt: np.ndarray  # [N, 4, 4]
    diagnostics: list[dict]
    seconds: float

    @property
    def lost(self) -> np.ndarray:
        """[N] bool: frames flagged lost."""
        return np.array([bool(d.get("tracking_lost")) for d in self.diagnostics])

    @property
    def predicted(self) -> np.ndarray:
        return np.array([bool(d.get("predicted")) for d in self.diagnostics])

    def all_finite(self) -> bool:
        return bool(np.isfinite(self.poses).all())

    def ate(self, frames: slice | np.ndarray = slice(None)) -> float:
        """ATE (m, Sim(3), RMSE) over ``frames`` (a slice, indices or a mask)."""
        est, gt = self.poses[frames], self.gt[frames]
        stamps = np.arange(len(est), dtype=np.float64)
        return float(evaluate_trajectory(est, gt, stamps, np.zeros(len(est), bool), "sim3")["ate_rmse_m"])

    def path_m(self) -> float:
        """Length of the true path (m)."""
        return float(np.linalg.norm(np.diff(self.gt[:, :3, 3], axis=0), axis=1).sum())

    def ate_without(self, inserted: range) -> float:
        """ATE over the frames that are not ``inserted`` (blank frames have no true pose to score)."""
        keep = np.ones(len(self.poses), bool)
        keep[list(inserted)] = False
        return self.ate(keep)

    def reacquired_within(self, images_return: int) -> int:
        """Frames from ``images_return`` to the first frame tracked again (0: at once)."""
        lost = self.lost[images_return:]
        return int(np.argmax(~lost)) if (~lost).any() else len(lost)

    def largest_move_m(self, frames: slice) -> float:
        """Largest distance (metres, after the run's Sim(3) alignment) any frame of ``frames`` moves from the first."""
        from giga.eval.trajectory import align_trajectory

        aligned = align_trajectory(self.poses, self.gt, "sim3")[frames, :3, 3]
        return float(np.max(np.linalg.norm(aligned - aligned[0], axis=1)))


def run_tracker(tracker: Tracker, frames: list[Frame]) -> TrackingRun:
    """Track ``frames`` through the pipeline with no other component (it bridges lost frames)."""
    start = time.perf_counter()
    result = Pipeline(Components(tracker=tracker)).run(frames)
    seconds = time.perf_counter() - start
    if result.error:
        raise RuntimeError(f"the run stopped: {result.error}")
    diagnostics = [{**r.diagnostics, "tracking_lost": r.tracking_lost} for r in result.frames]
    return TrackingRun(result.poses(), np.array([f.gt_pose for f in frames]), diagnostics, seconds)
