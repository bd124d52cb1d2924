"""The PnP pose covariance of loop verification against Monte Carlo: the gate must measure what it says."""

from __future__ import annotations

import cv2
import numpy as np

from giga.geometry import make_pose, so3_exp
from giga.loop.verify import rotation_uncertainty_deg

K = np.array([[288.0, 0.0, 239.5], [0.0, 288.0, 71.5], [0.0, 0.0, 1.0]])


def project(T, X):
    cam = X @ T[:3, :3].T + T[:3, 3]
    p = cam @ K.T
    return p[:, :2] / p[:, 2:]


def monte_carlo_rotation_std(T, X, sigma_px, trials=300, seed=0):
    rng = np.random.default_rng(seed)
    clean = project(T, X)
    rvec0 = cv2.Rodrigues(T[:3, :3])[0]
    errors = []
    for _ in range(trials):
        img = clean + rng.normal(0, sigma_px, clean.shape)
        _, rvec, _ = cv2.solvePnP(X, img, K, None, rvec0.copy(), T[:3, 3:].copy(), useExtrinsicGuess=True,
                                  flags=cv2.SOLVEPNP_ITERATIVE)
        delta = cv2.Rodrigues(cv2.Rodrigues(rvec)[0] @ T[:3, :3].T)[0][:, 0]  # left perturbation
        errors.append(delta)
    return float(np.degrees(np.sqrt(np.linalg.eigvalsh(np.cov(np.array(errors).T))[-1])))


def scene(depths, spread, n=60, seed=1):
    rng = np.random.default_rng(seed)
    z = rng.uniform(*depths, n)
    X = np.stack([rng.uniform(-spread, spread, n) * z, rng.uniform(-0.2, 0.2, n) * z, z], 1)
    return make_pose(so3_exp(np.array([0.01, 0.1, -0.02])), np.array([0.3, 0.0, -0.5])), X


def test_predicted_rotation_spread_matches_monte_carlo():
    for depths in ((3.0, 40.0), (28.0, 32.0)):  # well spread in depth, and all on one far plane (weak)
        T, X = scene(depths, spread=0.7)
        img = project(T, X) + np.random.default_rng(2).normal(0, 1.0, (len(X), 2))
        predicted = rotation_uncertainty_deg(T, X, img, K)
        measured = monte_carlo_rotation_std(T, X, sigma_px=1.0)
        assert 0.7 < predicted / measured < 1.4, (depths, predicted, measured)


def test_one_far_plane_is_less_determined_than_a_deep_scene():
    scenes = (scene((3, 40), 0.7), scene((28, 32), 0.7))
    deep, far = (rotation_uncertainty_deg(T, X, project(T, X), K) for T, X in scenes)
    assert far > 3 * deep
