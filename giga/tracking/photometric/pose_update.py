"""A small pose update applied to Gaussians, differentiably, so the renderer's gradients reach the pose.

The renderer takes a fixed (numpy) camera, so the update moves the scene instead of the camera:
the Gaussians are expressed once in the predicted camera's frame (the render camera is then the
identity), and each step applies ``D = (R(phi), t)`` to their means and quaternions in torch.
Seeing ``D X`` from the predicted camera is seeing ``X`` from the pose ``world_T_pred @ inv(D)``.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from giga.geometry import make_pose
from giga.types import Gaussians

_EPS2 = 1e-12  # keeps the rotation angle's derivative finite at phi = 0


def quaternion_of(phi: torch.Tensor) -> torch.Tensor:
    """[4] unit quaternion (w, x, y, z) of the rotation vector ``phi`` [3]."""
    half = 0.5 * torch.sqrt((phi * phi).sum() + _EPS2)
    return torch.cat([torch.cos(half)[None], torch.sin(half) / (2.0 * half) * phi])


def rotation_of(q: torch.Tensor) -> torch.Tensor:
    """[3, 3] rotation matrix of the unit quaternion ``q`` [4] (w, x, y, z)."""
    w, v = q[0], q[1:]
    cross = torch.stack([torch.stack([0 * w, -v[2], v[1]]), torch.stack([v[2], 0 * w, -v[0]]),
                         torch.stack([-v[1], v[0], 0 * w])])
    return (w * w - v @ v) * torch.eye(3, dtype=q.dtype) + 2.0 * torch.outer(v, v) + 2.0 * w * cross


def left_product(q: torch.Tensor) -> torch.Tensor:
    """[4, 4] matrix L with L @ b = q * b (Hamilton product), to rotate many quaternions at once."""
    w, x, y, z = q
    return torch.stack([torch.stack([w, -x, -y, -z]), torch.stack([x, w, -z, y]),
                        torch.stack([y, z, w, -x]), torch.stack([z, -y, x, w])])


def in_camera_frame(g: Gaussians, world_T_cam: np.ndarray) -> Gaussians:
    """``g`` expressed in the frame of the camera at ``world_T_cam`` (detached, float32)."""
    f64 = dict(dtype=torch.float64, device=g.means.device)
    R, t = torch.as_tensor(world_T_cam[:3, :3], **f64), torch.as_tensor(world_T_cam[:3, 3], **f64)
    means = (g.means.detach().double() - t) @ R  # R^T (m - t), in float64: world coordinates can be large
    x, y, z, w = Rotation.from_matrix(world_T_cam[:3, :3].T).as_quat()
    quats = g.quats.detach().double() @ left_product(torch.tensor([w, x, y, z], **f64)).T
    dtype = g.means.dtype
    return Gaussians(means.to(dtype), quats.to(dtype), g.scales.detach(), g.opacities.detach(), g.colors.detach())


def moved(g: Gaussians, phi: torch.Tensor, t: torch.Tensor) -> Gaussians:
    """``g`` under ``D = (R(phi), t)``; gradients flow to ``phi`` and ``t`` (float64 [3] each)."""
    like = dict(dtype=g.means.dtype, device=g.means.device)
    q = quaternion_of(phi)
    means = g.means @ rotation_of(q).T.to(**like) + t.to(**like)
    quats = g.quats @ left_product(q).T.to(**like)
    return Gaussians(means, quats, g.scales, g.opacities, g.colors)


def updated_pose(world_T_pred: np.ndarray, phi: torch.Tensor, t: torch.Tensor) -> np.ndarray:
    """The camera pose that sees the moved Gaussians as the predicted camera sees them: pred @ inv(D)."""
    with torch.no_grad():
        R = rotation_of(quaternion_of(phi.detach().double())).numpy()
        d = t.detach().double().numpy()
    return world_T_pred @ make_pose(R.T, -R.T @ d)
