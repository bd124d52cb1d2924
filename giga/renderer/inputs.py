"""What every rasteriser entry point accepts, checked in one place before any heavy work.

A bad shape or dtype raises ``ValueError`` (``TypeError`` for a non-tensor) naming the argument,
instead of an index error from deep inside a kernel. The camera is reduced to what the kernels
use: ``cam_T_world`` and the four intrinsics.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

#: Gaussians nearer than this (metres, view-space z) are culled, as in 3DGS and gsplat.
NEAR_PLANE = 0.01
#: Added to the 2D covariance's diagonal (pixels^2): gsplat's eps2d low-pass filter.
EPS2D = 0.3
#: Compositing, as in 3DGS (these three must match giga/renderer/csrc/rasterize.h): a Gaussian whose
#: alpha is below ALPHA_MIN draws nothing, alpha is clamped to ALPHA_MAX, and a pixel stops once its
#: transmittance falls below T_MIN.
ALPHA_MIN = 1.0 / 255.0
ALPHA_MAX = 0.99
T_MIN = 1e-4


@dataclass(frozen=True)
class View:
    """A pinhole view as the rasterisers use it; pixel (u, v) has its centre at (u, v) (OpenCV)."""

    viewmat: np.ndarray  # [4, 4] float64 cam_T_world
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int


def check_gaussians(means, quats, scales, opacities, colors) -> None:
    """Raise unless the five tensors are [N,3], [N,4], [N,3], [N], [N,3] of one float dtype and device."""
    n = None
    for name, t, tail in (("means", means, (3,)), ("quats", quats, (4,)), ("scales", scales, (3,)),
                          ("opacities", opacities, ()), ("colors", colors, (3,))):
        if not isinstance(t, torch.Tensor):
            raise TypeError(f"{name} must be a torch.Tensor, got {type(t).__name__}")
        n = int(t.shape[0]) if n is None and t.dim() > 0 else n
        if tuple(t.shape) != (n, *tail):
            raise ValueError(f"{name} must have shape {[n if n is not None else 'N', *tail]}, got {list(t.shape)}")
        if not t.dtype.is_floating_point:
            raise ValueError(f"{name} must be a floating-point tensor, got {t.dtype}")
        if t.dtype != means.dtype or t.device != means.device:
            raise ValueError(f"{name} is {t.dtype} on {t.device} but means is {means.dtype} on {means.device}")


def make_view(world_T_cam, K, width: int, height: int) -> View:
    """The view of a ``world_T_cam`` pose (numpy or torch [4, 4]) and camera matrix ``K`` [3, 3]."""
    pose = _as_matrix("world_T_cam", world_T_cam, (4, 4))
    k = _as_matrix("K", K, (3, 3))
    if not (k[0, 0] > 0 and k[1, 1] > 0):
        raise ValueError(f"K needs positive focal lengths, got fx={k[0, 0]}, fy={k[1, 1]}")
    if int(width) != width or int(height) != height or width <= 0 or height <= 0:
        raise ValueError(f"width and height must be positive integers, got {width}x{height}")
    return View(np.linalg.inv(pose), float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2]),
                int(width), int(height))


def background_tensor(background: Sequence[float] | torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    """[3] background colour in the dtype and on the device of ``like``."""
    bg = torch.as_tensor(background, dtype=like.dtype, device=like.device).detach()
    if tuple(bg.shape) != (3,):
        raise ValueError(f"background must be 3 numbers (RGB), got shape {list(bg.shape)}")
    return bg


def check_inputs(means, quats, scales, opacities, colors, world_T_cam, K, width, height, background):
    """All of the above: returns (View, background [3])."""
    check_gaussians(means, quats, scales, opacities, colors)
    return make_view(world_T_cam, K, width, height), background_tensor(background, means)


def _as_matrix(name: str, value, shape: tuple[int, int]) -> np.ndarray:
    if isinstance(value, torch.Tensor):
        value = value.detach().cpu().numpy()
    m = np.asarray(value, dtype=np.float64)
    if m.shape != shape or not np.all(np.isfinite(m)):
        raise ValueError(f"{name} must be a finite {shape[0]}x{shape[1]} matrix, got shape {list(m.shape)}")
    return m
