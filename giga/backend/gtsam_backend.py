"""Backend ``gtsam``: the same Sim(3) pose graph as ``sim3``, solved by gtsam (``gtsam_graph``)."""

from __future__ import annotations

import numpy as np

from giga.backend import gtsam_graph
from giga.backend.graph_backend import PoseGraphBackend
from giga.backend.pose_graph import Edges, SolveReport
from giga.errors import ComponentUnavailable

INSTALL = "pip install 'giga-slam[gtsam]' (or pip install 'gtsam>=4.3,<4.4')"


class GtsamBackend(PoseGraphBackend):
    solver_name = "gtsam"

    def __init__(
        self,
        **kwargs,  # PoseGraphBackend's settings, the same as backend=sim3's
    ):
        try:
            import gtsam  # noqa: F401 - only its presence is checked here
        except ImportError as exc:
            raise ComponentUnavailable(f"backend=gtsam needs the gtsam package ({exc}): {INSTALL}",
                                       "sim3") from None
        super().__init__(**kwargs)

    def _solve(self, poses: np.ndarray, edges: Edges) -> tuple[np.ndarray, SolveReport]:
        return gtsam_graph.optimize(poses, edges, iterations=self.iterations, lambda_init=self.lambda_init,
                                    tolerance=self.tolerance)
