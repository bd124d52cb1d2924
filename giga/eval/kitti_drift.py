"""The KITTI odometry devkit drift metric (``evaluate_odometry.cpp``), vectorised in numpy.

For every first frame (one in 10) and every segment length (100, 200, ..., 800 m of ground-truth
path) the segment ends at the first frame whose path distance from the first exceeds the length
(the devkit's strict ``>``). The error of a segment is ``inv(est_first_T_last) @ gt_first_T_last``
(the inverse of ``inv(gt_first_T_last) @ est_first_T_last``: same norm and angle, the devkit's order);
its translation norm and rotation angle are divided by the length and averaged over all segments.

It is computed on the raw, unaligned estimate, as the devkit does: it uses only relative motions,
so a rigid alignment of the estimate does not change it, while a global scale error shows up in it
in full (an estimate ``s`` times too large along a straight path gives about ``|s - 1| * 100`` %;
along a curved one less, since the error grows with the chord, not the path length).
"""

from __future__ import annotations

import numpy as np

SEGMENT_LENGTHS_M = (100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 800.0)
FIRST_FRAME_STEP = 10


def _relative(poses: np.ndarray, first: np.ndarray, last: np.ndarray) -> np.ndarray:
    """[M, 4, 4] ``first_T_last`` for index arrays ``first`` and ``last`` [M]."""
    return np.linalg.inv(poses[first]) @ poses[last]


def kitti_drift(est: np.ndarray, gt: np.ndarray) -> tuple[float | None, float | None]:
    """(translation error in %, rotation error in deg / 100 m) of est vs gt, both [N, 4, 4].

    (None, None) when the ground-truth path is shorter than the shortest segment (100 m).
    """
    est = np.asarray(est, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    if est.shape != gt.shape or est.ndim != 3 or est.shape[1:] != (4, 4):
        raise ValueError(f"est and gt must both be [N, 4, 4], got {est.shape} and {gt.shape}")
    steps = np.linalg.norm(np.diff(gt[:, :3, 3], axis=0), axis=1)
    dist = np.concatenate([[0.0], np.cumsum(steps)])  # [N] path distance along the GT
    firsts = np.arange(0, len(gt), FIRST_FRAME_STEP)
    t_errs, r_errs = [], []
    for length in SEGMENT_LENGTHS_M:
        lasts = np.searchsorted(dist, dist[firsts] + length, side="right")  # first index with dist > target
        ok = lasts < len(gt)
        first, last = firsts[ok], lasts[ok]
        if len(first) == 0:
            continue
        error = np.linalg.inv(_relative(est, first, last)) @ _relative(gt, first, last)  # the devkit's order
        cos = 0.5 * (np.trace(error[:, :3, :3], axis1=1, axis2=2) - 1.0)
        r_errs.append(np.arccos(np.clip(cos, -1.0, 1.0)) / length)
        t_errs.append(np.linalg.norm(error[:, :3, 3], axis=1) / length)
    if not t_errs:
        return None, None
    t_err = float(np.mean(np.concatenate(t_errs)))  # m / m
    r_err = float(np.mean(np.concatenate(r_errs)))  # rad / m
    return t_err * 100.0, float(np.degrees(r_err)) * 100.0


def kitti_drift_reference(est: np.ndarray, gt: np.ndarray) -> tuple[float, float]:
    """The devkit's loops (evaluate_odometry.cpp, calcSequenceErrors), transcribed as they are.

    Slow (quadratic in Python): the reference the vectorised ``kitti_drift`` is tested and
    benchmarked against.
    """
    dist = [0.0]
    for i in range(1, len(gt)):
        dist.append(dist[-1] + float(np.linalg.norm(gt[i, :3, 3] - gt[i - 1, :3, 3])))
    t_errs, r_errs = [], []
    for first in range(0, len(gt), 10):
        for length in range(100, 900, 100):
            last = next((i for i in range(first, len(gt)) if dist[i] > dist[first] + length), -1)
            if last == -1:
                continue
            delta_gt = np.linalg.inv(gt[first]) @ gt[last]
            delta_est = np.linalg.inv(est[first]) @ est[last]
            error = np.linalg.inv(delta_est) @ delta_gt
            d = 0.5 * (np.trace(error[:3, :3]) - 1.0)
            r_errs.append(np.arccos(max(min(d, 1.0), -1.0)) / length)
            t_errs.append(np.linalg.norm(error[:3, 3]) / length)
    return float(np.mean(t_errs)) * 100.0, float(np.degrees(np.mean(r_errs))) * 100.0
