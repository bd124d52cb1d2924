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
from giga.renderer.quaternions import quat_multiply, quat_to_rotmat
from giga.types import Gaussians

_EPS2 = 1e-12  # keeps the rotation angle's derivative finite at phi = 0


def quaternion_of(phi: torch.Tensor) -> torch.Tensor:
    """[4] unit quaternion (w, x, y, z) of the rotation vector ``phi`` [3]."""
    half = 0.5 * torch.sqrt((phi * phi).sum() + _EPS2)
    return torch.cat([torch.cos(half)[None], torch.sin(half) / (2.0 * half) * phi])


def in_camera_frame(g: Gaussians, world_T_cam: np.ndarray) -> Gaussians:
    """``g`` expressed in the frame of the camera at ``world_T_cam`` (detached, float32)."""
    f64 = dict(dtype=torch.float64, device=g.means.device)
    R, t = torch.as_tensor(world_T_cam[:3, :3], **f64), torch.as_tensor(world_T_cam[:3, 3], **f64)
    means = (g.means.detach().double() - t) @ R  # R^T (m - t), in float64: world coordinates can be large
    x, y, z, w = Rotation.from_matrix(world_T_cam[:3, :3].T).as_quat()
    quats = quat_multiply(torch.tensor([w, x, y, z], **f64), g.quats.detach().double())
    dtype = g.means.dtype
    return Gaussians(means.to(dtype), quats.to(dtype), g.scales.detach(), g.opacities.detach(), g.colors.detach())


def moved(g: Gaussians, phi: torch.Tensor, t: torch.Tensor) -> Gaussians:
    """``g`` under ``D = (R(phi), t)``; gradients flow to ``phi`` and ``t`` (float64 [3] each)."""
    like = dict(dtype=g.means.dtype, device=g.means.device)
    q = quaternion_of(phi)
    means = g.means @ quat_to_rotmat(q).T.to(**like) + t.to(**like)
    quats = quat_multiply(q.to(**like), g.quats)
    return Gaussians(means, quats, g.scales, g.opacities, g.colors)


def updated_pose(world_T_pred: np.ndarray, phi: torch.Tensor, t: torch.Tensor) -> np.ndarray:
    """The camera pose that sees the moved Gaussians as the predicted camera sees them: pred @ inv(D)."""
    with torch.no_grad():
        R = quat_to_rotmat(quaternion_of(phi.detach().double())).numpy()
        d = t.detach().double().numpy()
    return world_T_pred @ make_pose(R.T, -R.T @ d)
