"""Random scenes for the renderer tests: Gaussians in front of a random camera, as plain tensors."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from giga.geometry import make_pose, so3_exp


def random_scene(n: int = 300, width: int = 64, height: int = 48, seed: int = 0, behind: float = 0.05):
    """(tensors, world_T_cam, K): ``n`` Gaussians [float64] seen by a random pose; a fraction ``behind`` lie
    behind the camera. Opacities reach 1 (so alpha clamps) and pile up (so pixels stop early)."""
    rng = np.random.default_rng(seed)
    pose = make_pose(so3_exp(rng.normal(0, 0.3, 3)), rng.normal(0, 2, 3))
    fx = rng.uniform(0.6, 1.2) * width
    K = np.array([[fx, 0, width / 2 + rng.uniform(-3, 3)], [0, fx * rng.uniform(0.9, 1.1), height / 2], [0, 0, 1]])
    z = rng.uniform(1.5, 6, n)
    z[rng.random(n) < behind] *= -1
    x = rng.uniform(-0.7, 0.7, n) * np.abs(z) * width / fx
    y = rng.uniform(-0.7, 0.7, n) * np.abs(z) * height / fx
    cam = np.stack([x, y, z], 1)
    means = cam @ pose[:3, :3].T + pose[:3, 3]
    quats = rng.normal(size=(n, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    scales = np.exp(rng.uniform(np.log(0.02), np.log(1.0), (n, 3)))
    opacities = np.minimum(rng.uniform(0.05, 1.2, n), 1.0)
    colors = rng.random((n, 3))
    tensors = [torch.tensor(a, dtype=torch.float64) for a in (means, quats, scales, opacities, colors)]
    return tensors, pose, K


@pytest.fixture
def scene():
    return random_scene
