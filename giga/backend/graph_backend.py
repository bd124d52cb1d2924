"""What every Sim(3) pose-graph backend shares: the graph bookkeeping, the sigmas, the SE(3) return.

Odometry edges join consecutive keyframes (measured from the poses the tracker gave them), loop
edges come from verified loop candidates (a metric relative Sim(3)). The graph is optimised when a
loop arrives. Keyframe poses go back as SE(3): the optimised rotation and position, the scale of
each node dropped, because the tracker and the map keep working in metres (metric depth); the
scale of a node only serves to spread a loop's correction along the chain. A subclass supplies only
the solver (``_solve``), so ``backend=sim3`` and ``backend=gtsam`` optimise the very same graph.
"""

from __future__ import annotations

import logging
import time
from abc import abstractmethod

import numpy as np

from giga.backend import lie
from giga.backend.pose_graph import LOOP_SIGMA, ODOMETRY_SIGMA, Edges, SolveReport, information
from giga.checkpoint import Stateful
from giga.errors import ConfigError
from giga.geometry import inverse
from giga.interfaces import Backend
from giga.types import Keyframe, LoopCandidate, PoseUpdates

log = logging.getLogger(__name__)


def to_se3(S: np.ndarray) -> np.ndarray:
    """[N, 4, 4] SE(3) poses of [N, 4, 4] Sim(3) ones: rotation and position kept, scale dropped."""
    R, t, _ = lie.decompose(S)
    out = np.zeros_like(S)
    out[:, :3, :3], out[:, :3, 3], out[:, 3, 3] = R, t, 1.0
    return out


class PoseGraphBackend(Backend, Stateful):
    solver_name = "pose graph"  # for the log line
    STATE = ("_poses", "_edges", "_pending_loops", "last_solve")
    APPENDED = ("_edges",)

    def __init__(
        self,
        iterations: int = 30,  # at most this many Levenberg-Marquardt iterations per solve (>= 1)
        lambda_init: float = 1e-6,  # LM damping added to the diagonal of H at the start, then Nielsen's rule
        tolerance: float = 1e-6,  # stop when a step lowers the cost by less than this share of it
        # sigmas of an odometry edge: translation (m), rotation (deg), log scale
        odometry_sigma: tuple[float, float, float] = ODOMETRY_SIGMA,
        loop_sigma: tuple[float, float, float] = LOOP_SIGMA,  # the same for a verified loop edge
    ):
        if iterations < 1:
            raise ConfigError(f"backend.iterations must be >= 1, got {iterations}")
        if not lambda_init > 0:
            raise ConfigError(f"backend.lambda_init must be > 0 (1e-6 is the reference's), got {lambda_init}")
        if not tolerance >= 0:
            raise ConfigError(f"backend.tolerance must be >= 0 (a relative cost decrease), got {tolerance}")
        self.iterations, self.lambda_init, self.tolerance = iterations, lambda_init, tolerance
        self.odometry_info = information(*odometry_sigma)
        self.loop_info = information(*loop_sigma)
        self._poses: list[np.ndarray] = []  # the SE(3) pose the pipeline holds per keyframe
        self._edges: list[tuple[int, int, np.ndarray, np.ndarray]] = []
        self._pending_loops = 0
        self.last_solve: dict = {}

    @abstractmethod
    def _solve(self, poses: np.ndarray, edges: Edges) -> tuple[np.ndarray, SolveReport]:
        """Optimised [N, 4, 4] Sim(3) poses (giga's matrix convention), the first one held fixed,
        with ``iterations``, ``lambda_init`` and ``tolerance`` as ``pose_graph.optimize`` reads them."""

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
        nodes, report = self._solve(old, edges)
        self.last_solve = {"iterations": report.iterations, "cost_before": report.cost_before,
                           "cost_after": report.cost_after, "seconds": time.perf_counter() - start}
        log.info("%s pose graph: %d keyframes, %d edges, cost %.4g -> %.4g in %d iterations (%.2f s)",
                 self.solver_name, len(nodes), len(self._edges), report.cost_before, report.cost_after,
                 report.iterations, self.last_solve["seconds"])
        self._pending_loops = 0
        new = to_se3(nodes)
        self._poses = list(new)
        return PoseUpdates(tuple(range(len(nodes))), old, new)
