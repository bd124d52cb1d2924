"""Which spheres a camera can see: the culling test both Gaussian maps make before decoding a view."""

from __future__ import annotations

import torch

from giga.geometry import inverse
from giga.types import Camera

NEAR_PLANE_M = 0.01


def frustum_visible(points: torch.Tensor, radius: torch.Tensor, camera: Camera) -> torch.Tensor:
    """[N] bool: the sphere (points [N, 3] world, radius [N]) meets the camera's view frustum."""
    K = camera.intrinsics
    cam_T_world = torch.as_tensor(inverse(camera.world_T_cam), dtype=points.dtype, device=points.device)
    p = points @ cam_T_world[:3, :3].T + cam_T_world[:3, 3]  # [N, 3] camera frame
    # Inward normals of the four side planes through the centre (image edges at -0.5 and W - 0.5).
    left, right = (-0.5 - K.cx) / K.fx, (K.width - 0.5 - K.cx) / K.fx
    top, bottom = (-0.5 - K.cy) / K.fy, (K.height - 0.5 - K.cy) / K.fy
    normals = torch.tensor([[1.0, 0.0, -left], [-1.0, 0.0, right], [0.0, 1.0, -top], [0.0, -1.0, bottom]],
                           dtype=points.dtype, device=points.device)
    normals = normals / normals.norm(dim=1, keepdim=True)
    inside_sides = ((p @ normals.T) >= -radius[:, None]).all(dim=1)
    return inside_sides & (p[:, 2] >= NEAR_PLANE_M - radius)
