"""Where a new anchor's k Gaussians start: on the k pixels around the pixel that made it.

Scaffold-GS starts all k offsets at the anchor and lets thousands of steps spread and colour them;
a SLAM map on a CPU gets a few steps per keyframe. So the k offsets of a new anchor start on a
small grid of pixels around its pixel (``patch_grid``), back-projected with their own depth and
coloured like them: a keyframe's new anchors then draw it nearly pixel for pixel at once (1 in 26
pixels makes an anchor and 24 offsets cover 5 x 5 pixels). A neighbour whose depth differs from
the centre's by more than ``DEPTH_STEP`` lies across a depth edge (often the sky) and starts on the
centre pixel instead, so an anchor's Gaussians stay near it. Landmarks (no depth map) give
fronto-parallel patches at the landmark's depth.
"""

from __future__ import annotations

import math

import numpy as np

from giga.geometry import transform_points
from giga.types import Intrinsics

DEPTH_STEP = 0.1  # relative depth change that marks a depth edge


def patch_grid(k: int) -> np.ndarray:
    """[k, 2] cells (du, dv) of a square grid: the centre first, then the nearest ones."""
    side = 2 * math.ceil((math.sqrt(k) - 1) / 2) + 1
    r = np.arange(side) - side // 2
    cells = np.stack(np.meshgrid(r, r, indexing="xy"), axis=-1).reshape(-1, 2)
    order = np.lexsort((cells[:, 0], cells[:, 1], np.abs(cells).max(axis=1), (cells ** 2).sum(axis=1)))
    return cells[order[:k]]


def pixel_patches(pixels: np.ndarray, z: np.ndarray, depth_map: np.ndarray | None, image: np.ndarray,
                  K: Intrinsics, pose: np.ndarray, k: int, gap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World positions [N, k, 3] and colours [N, k, 3] of the patches around ``pixels`` [N, 2] (u, v;
    centre depth ``z`` [N]) on ``image`` [H, W, 3] in [0, 1], with ``gap`` [N] pixels between cells."""
    uv = np.rint(pixels[:, None, :] + patch_grid(k)[None] * gap[:, None, None]).astype(np.int64)  # [N, k, 2]
    uv[..., 0] = uv[..., 0].clip(0, K.width - 1)
    uv[..., 1] = uv[..., 1].clip(0, K.height - 1)
    zc = np.broadcast_to(z[:, None], uv.shape[:2])
    zn = zc if depth_map is None else depth_map[uv[..., 1], uv[..., 0]].astype(np.float64)
    edge = ~(np.abs(zn - zc) <= DEPTH_STEP * zc)  # NaN-safe: anything not close is an edge
    uv = np.where(edge[..., None], pixels[:, None, :], uv)
    zn = np.where(edge, zc, zn)
    u, v = uv[..., 0], uv[..., 1]
    cam = np.stack([(u - K.cx) / K.fx * zn, (v - K.cy) / K.fy * zn, zn], axis=-1)  # [N, k, 3]
    world = transform_points(pose, cam.reshape(-1, 3)).reshape(cam.shape)
    return world, image[v, u]
