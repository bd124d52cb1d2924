"""The pose graph of ``giga.backend.pose_graph`` solved by gtsam: ``Similarity3`` values,
``BetweenFactorSimilarity3`` edges, a prior on each fixed node and gtsam's Levenberg-Marquardt.

Conventions, checked numerically in ``tests/backend/test_gtsam_backend.py``:

- gtsam's ``Similarity3`` matrix is ``[R, t; 0, 1/s]`` (it maps ``p -> s (R p + t)``); giga's is
  ``[sR, t'; 0, 1]``. They are the same projective matrix up to the factor ``s``, so
  ``t = t' / s`` and giga's matrix is gtsam's divided by its corner entry.
- gtsam's tangent is ``(omega, u, lambda)``, giga's ``(rho, phi, sigma)`` = ``(u, omega, lambda)``:
  rotation first, so the sigmas of the noise models are reordered with ``TO_GTSAM``.
- A ``BetweenFactor`` error is ``Logmap(D^-1 S_i^-1 S_j)`` with the right-perturbation retract
  ``S exp(d)``, the residual giga's solver uses, and gtsam's error is half giga's cost.

One difference remains: gtsam 4.3 linearises that error with the identity for the derivative of
``Similarity3::Logmap`` (its Jacobian in ``S_j`` is exactly I; the true one is ``Jr^-1(r)``, which
giga uses to second order). Where the optimum keeps small residuals (drifting Sim(3) odometry with
loops, KITTI 00: 0.02 mm apart) the two optima coincide; where it keeps residuals of 0.1-0.3 (SE(3)
odometry with scale drift against metric loops) gtsam stops at a point that is not stationary
(directional derivatives of the cost ~1 where giga's are 0) and of higher cost, 0.38 m away on
KITTI 00 with every 5th pose a keyframe.
"""

from __future__ import annotations

import numpy as np

from giga.backend.pose_graph import Edges, SolveReport, on_the_group

#: giga tangent index of each gtsam tangent component.
TO_GTSAM = np.array([3, 4, 5, 0, 1, 2, 6])
FIXED_SIGMA = 1e-6  # of the prior that holds a fixed node (gauge): tight, yet well conditioned


def to_similarity3(S: np.ndarray):
    import gtsam

    s = float(np.cbrt(np.linalg.det(S[:3, :3])))
    return gtsam.Similarity3(gtsam.Rot3(S[:3, :3] / s), S[:3, 3] / s, s)


def from_similarity3(value) -> np.ndarray:
    M = value.matrix()
    return M / M[3, 3]


def _noise(weight: np.ndarray, cache: dict):
    """A diagonal noise model for a [7] giga-ordered information vector, shared by equal edges."""
    import gtsam

    key = weight.tobytes()
    if key not in cache:
        cache[key] = gtsam.noiseModel.Diagonal.Sigmas(1.0 / np.sqrt(weight[TO_GTSAM]))
    return cache[key]


def build_graph(poses: np.ndarray, edges: Edges, fixed: tuple[int, ...] = (0,)):
    """(gtsam.NonlinearFactorGraph, gtsam.Values) of the graph, initial values from ``poses``."""
    import gtsam

    graph, values, noise = gtsam.NonlinearFactorGraph(), gtsam.Values(), {}
    for k, S in enumerate(poses):
        values.insert(k, to_similarity3(S))
    for i, j, D, w in zip(edges.i, edges.j, edges.measured, edges.weight, strict=True):
        graph.add(gtsam.BetweenFactorSimilarity3(int(i), int(j), to_similarity3(D), _noise(w, noise)))
    prior = gtsam.noiseModel.Isotropic.Sigma(7, FIXED_SIGMA)
    for k in fixed:
        graph.add(gtsam.PriorFactorSimilarity3(int(k), values.atSimilarity3(int(k)), prior))
    return graph, values


def optimize(poses: np.ndarray, edges: Edges, fixed: tuple[int, ...] = (0,), iterations: int = 30,
             lambda_init: float = 1e-6, tolerance: float = 1e-6) -> tuple[np.ndarray, SolveReport]:
    """Optimised [N, 4, 4] Sim(3) poses (giga's matrices), as ``pose_graph.optimize`` does it.

    The same damping (``H + lambda I``, lambda from ``lambda_init`` by Nielsen's rule: gtsam's
    ``useFixedLambdaFactor = false``) and the same stop (a step lowering the cost by less than
    ``tolerance`` of it).
    """
    import gtsam

    graph, values = build_graph(*on_the_group(poses, edges), fixed)
    params = gtsam.LevenbergMarquardtParams()
    params.setMaxIterations(iterations)
    params.setlambdaInitial(lambda_init)
    params.setlambdaFactor(2.0)  # Nielsen's growth factor after a first rejected step
    params.setUseFixedLambdaFactor(False)
    params.setDiagonalDamping(False)
    params.setRelativeErrorTol(tolerance)
    params.setAbsoluteErrorTol(0.0)
    optimizer = gtsam.LevenbergMarquardtOptimizer(graph, values, params)
    result = optimizer.optimize()
    out = np.stack([from_similarity3(result.atSimilarity3(k)) for k in range(len(poses))])
    report = SolveReport(int(optimizer.iterations()), 2.0 * graph.error(values), 2.0 * graph.error(result))
    return out, report
