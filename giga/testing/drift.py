"""A drifting monocular pose graph made from a real trajectory, with loops at its true revisits.

Used by the backend tests and benchmark. The generative model is the one Sim(3) pose-graph
optimisation is for (Strasdat et al. 2010): each odometry edge measures the true relative motion
``T_k^-1 T_k+1`` times a small similarity error, a log-scale error (a constant rate, so the scale
drifts by ``scale_drift`` over the sequence, plus noise) and a yaw error. Integrating the edges
gives the drifting initial estimate, whose scale and heading wander. Loop edges measure the true
``T_a^-1 T_b`` between frames that revisit a place (as a verified loop with metric depth in both
keyframes would).
"""

from __future__ import annotations

import numpy as np

from giga.backend import lie
from giga.backend.pose_graph import LOOP_SIGMA, ODOMETRY_SIGMA, Edges, information
from giga.geometry import inverse, make_pose, so3_exp


def revisits(gt: np.ndarray, radius_m: float = 3.0, min_gap: int = 200, every: int = 10) -> list[tuple[int, int]]:
    """Pairs (i, j), j > i + min_gap, whose ground-truth positions lie within ``radius_m``,
    thinned to one pair per ``every`` frames of j."""
    xyz = gt[:, :3, 3]
    pairs = []
    for j in range(min_gap, len(gt), every):
        d = np.linalg.norm(xyz[: j - min_gap] - xyz[j], axis=1)
        if len(d) and d.min() < radius_m:
            pairs.append((int(np.argmin(d)), j))
    return pairs


def drifting_graph(gt: np.ndarray, loops: list[tuple[int, int]], seed: int = 0, scale_drift: float = 0.2,
                   scale_walk: float = 0.0005, yaw_noise_deg: float = 0.02,
                   odometry_info: np.ndarray | None = None,
                   loop_info: np.ndarray | None = None) -> tuple[np.ndarray, Edges]:
    """(drifting initial Sim(3) poses [N, 4, 4], the pose graph) for ground truth ``gt`` [N, 4, 4]."""
    rng = np.random.default_rng(seed)
    n = len(gt)
    truth = lie.project(np.asarray(gt, dtype=np.float64))  # a text file's rotations are off SO(3) by ~1e-6
    scale_error = scale_drift / max(n - 1, 1) + rng.normal(0.0, scale_walk, n - 1)  # log scale per motion
    yaw = np.radians(rng.normal(0.0, yaw_noise_deg, n - 1))
    odometry = np.stack([
        inverse(truth[k]) @ truth[k + 1] @ make_pose(so3_exp(np.array([0.0, yaw[k], 0.0])), np.zeros(3),
                                                     np.exp(scale_error[k]))
        for k in range(n - 1)
    ])
    initial = [truth[0]]
    for rel in odometry:
        initial.append(initial[-1] @ rel)
    loop_rel = np.stack([inverse(truth[a]) @ truth[b] for a, b in loops]) if loops else np.zeros((0, 4, 4))
    # by default the information the backends give their edges (giga-plugins --settings backend/sim3)
    odometry_info = information(*ODOMETRY_SIGMA) if odometry_info is None else odometry_info
    loop_info = information(*LOOP_SIGMA) if loop_info is None else loop_info
    edges = Edges(
        i=np.concatenate([np.arange(n - 1), np.array([a for a, _ in loops], dtype=int)]),
        j=np.concatenate([np.arange(1, n), np.array([b for _, b in loops], dtype=int)]),
        measured=np.concatenate([odometry, loop_rel]),
        weight=np.concatenate([np.tile(odometry_info, (n - 1, 1)), np.tile(loop_info, (len(loops), 1))]),
    )
    return np.stack(initial), edges
