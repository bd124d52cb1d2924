"""The MonoGS tracking loss: L1 on pixels the map covers (and that carry texture), plus depth L1.

Pixels count when the rendered opacity reaches ``min_alpha`` (the map is really there) and, for
colour, when the image's gradient reaches ``min_gradient`` (flat pixels only add noise to the pose
gradient). Depth counts where the frame's depth prediction is valid. The two terms are mixed as
MonoGS mixes them: ``(1 - depth_weight) * L1_rgb + depth_weight * L1_depth``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch

from giga.map.losses import expose
from giga.map.views import resize_depth
from giga.renderer.renderers import expected_depth
from giga.types import DepthPrediction, Frame, Intrinsics, RenderOutput


@dataclass(frozen=True)
class Target:
    """One frame at tracking resolution."""

    image: torch.Tensor  # [H, W, 3] float32 in [0, 1]
    textured: torch.Tensor  # [H, W] bool: image gradient >= min_gradient
    depth: torch.Tensor | None  # [H, W] float32, 0 = invalid; None without a depth prediction

    def to(self, device) -> Target:
        """The same target on ``device`` (where the renderer's output lives)."""
        depth = None if self.depth is None else self.depth.to(device)
        return Target(self.image.to(device), self.textured.to(device), depth)


def make_target(frame: Frame, depth: DepthPrediction | None, K: Intrinsics, min_gradient: float) -> Target:
    image = frame.image
    if image.shape[:2] != (K.height, K.width):
        image = cv2.resize(image, (K.width, K.height), interpolation=cv2.INTER_AREA)
    rgb = image.astype(np.float32) / 255.0
    gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    gradient = np.hypot(cv2.Sobel(gray, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(gray, cv2.CV_32F, 0, 1, ksize=3)) / 8.0
    prior = None
    if depth is not None and depth.depth.size:
        d = resize_depth(np.asarray(depth.depth, np.float32), K.width, K.height)
        prior = torch.from_numpy(np.where(np.isfinite(d) & (d > 0), d, 0.0).astype(np.float32))
    return Target(torch.from_numpy(rgb), torch.from_numpy(gradient >= min_gradient), prior)


def covered(out: RenderOutput, min_alpha: float) -> torch.Tensor:
    """[H, W] bool: pixels where the map is opaque enough to be trusted."""
    return out.alpha.detach() >= min_alpha


def tracking_loss(out: RenderOutput, target: Target, exposure: torch.Tensor | None, min_alpha: float,
                  depth_weight: float) -> torch.Tensor:
    """The scalar loss of one render (0-dimensional tensor); NaN-free when nothing is covered."""
    target = target.to(out.color.device)  # a no-op unless the renderer runs elsewhere (gsplat on CUDA)
    mask = covered(out, min_alpha)
    color = out.color if exposure is None else expose(out.color, exposure)
    rgb_mask = mask & target.textured
    rgb = (color - target.image).abs().sum(-1)[rgb_mask].sum() / (3.0 * rgb_mask.sum().clamp(min=1))
    if target.depth is None or depth_weight <= 0:
        return rgb
    depth_mask = mask & (target.depth > 0)
    rendered = expected_depth(out, min_alpha)
    d = (rendered - target.depth).abs()[depth_mask].sum() / depth_mask.sum().clamp(min=1)
    return (1.0 - depth_weight) * rgb + depth_weight * d
