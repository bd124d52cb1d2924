"""A nerfstudio dataset: ``transforms.json`` beside ``images/``, and the map's points as ``sparse_pc.ply``.

nerfstudio's format: one OPENCV camera without distortion, each frame's camera-to-world matrix in
the OpenGL camera convention (x right, y up, z backwards), ``ply_file_path`` naming the points that
splatfacto starts from, and ``applied_transform``, the world transform the export applied.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from giga.atomic import replacing
from giga.types import Intrinsics

TRANSFORMS = "transforms.json"
POINTS = "sparse_pc.ply"
OPENCV_TO_OPENGL_CAMERA = np.diag([1.0, -1.0, -1.0, 1.0])  # flips the camera's y and z axes


def write_nerfstudio(folder: Path, camera: Intrinsics, names: list[str], world_T_cams: np.ndarray,
                     xyz: np.ndarray, rgb: np.ndarray, world_transform: np.ndarray) -> Path:
    """Write ``transforms.json`` for ``images/NAME`` with poses [N, 4, 4] world_T_cam (OpenCV cameras,
    already in the export's world) and the points ``xyz`` / ``rgb``; its path."""
    K = camera
    frames = [{"file_path": f"images/{name}", "transform_matrix": (pose @ OPENCV_TO_OPENGL_CAMERA).tolist()}
              for name, pose in zip(names, world_T_cams, strict=True)]
    transforms = {"camera_model": "OPENCV", "fl_x": K.fx, "fl_y": K.fy, "cx": K.cx, "cy": K.cy,
                  "w": K.width, "h": K.height, "k1": 0.0, "k2": 0.0, "p1": 0.0, "p2": 0.0,
                  "frames": frames, "applied_transform": np.asarray(world_transform)[:3].tolist()}
    if len(xyz):
        write_point_cloud(folder / POINTS, xyz, rgb)
        transforms["ply_file_path"] = POINTS
    path = folder / TRANSFORMS
    with replacing(path) as tmp:
        tmp.write_text(json.dumps(transforms, indent=2) + "\n")
    return path


def write_point_cloud(path: Path, xyz: np.ndarray, rgb: np.ndarray) -> None:
    """A binary PLY of coloured points (x y z float, red green blue uchar), as Open3D reads them."""
    rows = np.zeros(len(xyz), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"),
                                     ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    for i, axis in enumerate("xyz"):
        rows[axis] = xyz[:, i]
    for i, channel in enumerate(("red", "green", "blue")):
        rows[channel] = rgb[:, i]
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {len(rows)}",
              *(f"property float {a}" for a in "xyz"), *(f"property uchar {c}" for c in ("red", "green", "blue")),
              "end_header"]
    with replacing(path) as tmp:
        tmp.write_bytes(("\n".join(header) + "\n").encode("ascii") + rows.tobytes())
