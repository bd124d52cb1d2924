"""The map's splats as a 3DGS PLY in the export's world, at the SH degree a viewer wants."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from giga.map.ply import save_ply
from giga.types import Gaussians

SPLATS = "splats.ply"


def transform_gaussians(gaussians: Gaussians, world_transform: np.ndarray) -> Gaussians:
    """``gaussians`` moved by the rigid ``world_transform`` [4, 4]: centres moved, orientations turned."""
    A = np.asarray(world_transform, np.float64)
    if not np.allclose(A[:3, :3] @ A[:3, :3].T, np.eye(3)) or np.linalg.det(A[:3, :3]) < 0:
        raise ValueError("a world transform of splats must be a rotation and a translation")
    means = gaussians.means.double().numpy() @ A[:3, :3].T + A[:3, 3]
    wxyz = gaussians.quats.double().numpy()
    turned = Rotation.from_matrix(A[:3, :3]) * Rotation.from_quat(wxyz[:, [1, 2, 3, 0]])  # scipy: x y z w
    quats = turned.as_quat()[:, [3, 0, 1, 2]]

    def tensor(a):
        return torch.from_numpy(np.ascontiguousarray(a)).to(gaussians.means.dtype)

    return Gaussians(means=tensor(means), quats=tensor(quats), scales=gaussians.scales,
                     opacities=gaussians.opacities, colors=gaussians.colors)


def write_splats(path: Path, gaussians: Gaussians, world_transform: np.ndarray, sh_degree: int) -> Path:
    save_ply(str(path), transform_gaussians(gaussians, world_transform), sh_degree=sh_degree)
    return path
