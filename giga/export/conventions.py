"""The world frames an export can be written in, as one 4x4 transform applied to giga's world.

giga's world is its first camera's OpenCV frame (x right, y down, z forward): a splat viewer that
takes y as up shows such a map upside down and behind the viewer. ``opengl`` turns the world half a
turn about x (y up, z backwards), as OpenGL and most viewers expect; cameras keep their own
convention in each format (COLMAP's OpenCV, nerfstudio's OpenGL).
"""

from __future__ import annotations

import numpy as np

from giga.geometry import transform_points

WORLD_TRANSFORMS = {
    "opencv": np.eye(4),
    "opengl": np.diag([1.0, -1.0, -1.0, 1.0]),
}
NOTES = {
    "opencv": "giga's world: the first camera's OpenCV frame (x right, y down, z forward)",
    "opengl": "giga's world turned 180 degrees about x (x right, y up, z backwards)",
}


def world_transform(convention: str) -> np.ndarray:
    """[4, 4] new_world_T_giga_world for ``convention``."""
    if convention not in WORLD_TRANSFORMS:
        raise ValueError(f"convention must be one of {', '.join(WORLD_TRANSFORMS)}, got {convention!r}")
    return WORLD_TRANSFORMS[convention].copy()


def transformed(world_transform: np.ndarray, world_T_cams: np.ndarray, xyz: np.ndarray):
    """Poses [N, 4, 4] world_T_cam and points [P, 3] moved into the export's world."""
    return np.einsum("ij,njk->nik", world_transform, world_T_cams), transform_points(world_transform, xyz)
