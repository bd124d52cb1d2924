"""A COLMAP text model: ``sparse/0/{cameras,images,points3D}.txt`` beside ``images/``.

The layout COLMAP, pycolmap, gsplat's and nerfstudio's COLMAP loaders read. One PINHOLE camera (giga
tracks undistorted images); each image's world-to-camera pose; the map's points with their colours
and no 2D tracks (giga keeps no feature tracks after the run).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from giga.geometry import inverse
from giga.types import Intrinsics

SPARSE = Path("sparse") / "0"


def write_colmap(folder: Path, camera: Intrinsics, names: list[str], world_T_cams: np.ndarray,
                 xyz: np.ndarray, rgb: np.ndarray) -> Path:
    """Write the model for images ``names`` (in ``folder/images``) with poses [N, 4, 4] world_T_cam
    and points ``xyz`` [P, 3] / ``rgb`` [P, 3] uint8; the model's folder."""
    model = folder / SPARSE
    model.mkdir(parents=True, exist_ok=True)
    K = camera
    (model / "cameras.txt").write_text(
        "# CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]\n"
        f"1 PINHOLE {K.width} {K.height} {_numbers(K.fx, K.fy, K.cx, K.cy)}\n")
    lines = ["# IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME, then its 2D points (none)"]
    for image_id, (name, pose) in enumerate(zip(names, world_T_cams, strict=True), start=1):
        cam_T_world = inverse(pose)
        qx, qy, qz, qw = Rotation.from_matrix(cam_T_world[:3, :3]).as_quat()
        t = cam_T_world[:3, 3]
        lines += [f"{image_id} {_numbers(qw, qx, qy, qz, *t)} 1 {name}", ""]
    (model / "images.txt").write_text("\n".join(lines) + "\n")
    points = ["# POINT3D_ID X Y Z R G B ERROR TRACK[]"]
    points += [f"{i} {_numbers(*p)} {c[0]} {c[1]} {c[2]} 0"
               for i, (p, c) in enumerate(zip(xyz, np.asarray(rgb).tolist(), strict=True), start=1)]
    (model / "points3D.txt").write_text("\n".join(points) + "\n")
    return model


def _numbers(*values) -> str:
    """Floats as text that reads back to the same float64."""
    return " ".join(f"{float(v):.17g}" for v in values)
