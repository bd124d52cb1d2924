"""Comparing an estimated relative pose with the ground truth (tests and experiments)."""

from __future__ import annotations

import numpy as np

from giga.geometry import inverse, rotation_angle_deg


def pose_error(estimate: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """(translation m, rotation deg) between two relative poses; a Sim(3) estimate's scale is compared separately."""
    s = np.cbrt(np.linalg.det(estimate[:3, :3]))
    err = inverse(truth) @ estimate
    return float(np.linalg.norm(estimate[:3, 3] - truth[:3, 3])), rotation_angle_deg(err[:3, :3] / s)
