"""Backend ``sim3``: the paper's Sim(3) pose graph over all keyframes, solved by giga's own LM
(``giga.backend.pose_graph``). The graph and the SE(3) return convention are in ``graph_backend``."""

from __future__ import annotations

import numpy as np

from giga.backend.graph_backend import PoseGraphBackend
from giga.backend.pose_graph import Edges, SolveReport, optimize


class Sim3Backend(PoseGraphBackend):
    solver_name = "sim3"

    def _solve(self, poses: np.ndarray, edges: Edges) -> tuple[np.ndarray, SolveReport]:
        return optimize(poses, edges, iterations=self.iterations, lambda_init=self.lambda_init,
                        tolerance=self.tolerance)
