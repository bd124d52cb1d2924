"""Backend ``sim3``: the paper's Sim(3) pose graph over all keyframes, solved by giga's own LM.

Odometry edges join consecutive keyframes (measured from the poses the tracker gave them), loop
edges come from verified loop candidates (a metric relative Sim(3)). The graph is optimised when a
loop arrives. Keyframe poses go back as SE(3): the optimised rotation and position, the scale of
each node dropped, because the tracker and the map keep working in metres (metric depth); the
scale of a node only serves to spread a loop's correction along the chain.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from giga.backend.pose_graph import Edges, optimize
from giga.geometry import decompose, inverse, make_pose
from giga.interfaces import Backend
from giga.types import Keyframe, LoopCandidate, PoseUpdates

log = logging.getLogger(__name__)


def information(sigma_translation_m: float, sigma_rotation_deg: float, sigma_log_scale: float) -> np.ndarray:
    """[7] diagonal information (1 / sigma^2) of a Sim(3) residual (rho, phi, sigma)."""
    sigmas = [sigma_translation_m] * 3 + [np.radians(sigma_rotation_deg)] * 3 + [sigma_log_scale]
    if min(sigmas) <= 0:
        raise ValueError("backend sigmas must be > 0")
    return 1.0 / np.square(sigmas)


def to_se3(S: np.ndarray) -> np.ndarray:
    R, t, _ = decompose(S)
    return make_pose(R, t)


class Sim3Backend(Backend):
    def __init__(self, iterations: int = 30, lambda_init: float = 1e-6,
                 odometry_sigma: tuple[float, float, float] = (0.02, 0.05, 0.002),
                 loop_sigma: tuple[float, float, float] = (0.05, 0.1, 0.01)):
        if iterations < 1:
            raise ValueError("backend.iterations must be >= 1")
        self.iterations, self.lambda_init = iterations, lambda_init
        self.odometry_info = information(*odometry_sigma)
        self.loop_info = information(*loop_sigma)
        self._poses: list[np.ndarray] = []  # the SE(3) pose the pipeline holds per keyframe
        self._edges: list[tuple[int, int, np.ndarray, np.ndarray]] = []
        self._pending_loops = 0
        self.last_solve: dict = {}

    def add_keyframe(self, keyframe: Keyframe) -> None:
        pose = np.asarray(keyframe.pose, dtype=np.float64)
        if keyframe.id != len(self._poses):
            raise ValueError(f"keyframes must arrive in order: expected {len(self._poses)}, got {keyframe.id}")
        if self._poses:
            self._edges.append((keyframe.id - 1, keyframe.id, inverse(self._poses[-1]) @ pose, self.odometry_info))
        self._poses.append(pose.copy())

    def add_loop(self, candidate: LoopCandidate) -> None:
        if candidate.match_T_query is None:
            raise ValueError("loop candidates reach the backend verified, with match_T_query set")
        n = len(self._poses)
        if not (0 <= candidate.match_id < n and 0 <= candidate.query_id < n):
            raise ValueError(f"loop {candidate.match_id}->{candidate.query_id} names a keyframe not in the graph")
        measured = np.asarray(candidate.match_T_query, dtype=np.float64)
        self._edges.append((candidate.match_id, candidate.query_id, measured, self.loop_info))
        self._pending_loops += 1

    def optimize(self) -> PoseUpdates | None:
        if not self._pending_loops:
            return None
        i, j, measured, info = zip(*self._edges, strict=True)
        edges = Edges(np.array(i), np.array(j), np.stack(measured), np.stack(info))
        start = time.perf_counter()
        old = np.stack(self._poses)
        # Every solve starts from the unit-scale poses the pipeline holds, so the graph's metric
        # edges mean the same in every solve.
        nodes, report = optimize(old, edges, iterations=self.iterations,
                                 lambda_init=self.lambda_init)
        self.last_solve = {"iterations": report.iterations, "cost_before": report.cost_before,
                           "cost_after": report.cost_after, "seconds": time.perf_counter() - start}
        log.info("sim3 pose graph: %d keyframes, %d edges, cost %.4g -> %.4g in %d iterations (%.2f s)",
                 len(nodes), len(self._edges), report.cost_before, report.cost_after, report.iterations,
                 self.last_solve["seconds"])
        self._pending_loops = 0
        self._poses = [to_se3(S) for S in nodes]
        return PoseUpdates(tuple(range(len(nodes))), old, np.stack(self._poses))
