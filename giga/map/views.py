"""A keyframe as the map optimises against it: camera, image, prior depth and edges at render size.

Maps work at ``render_width`` pixels wide (the paper's 480, height in proportion), never wider than
the frame. Targets are resampled once per keyframe and cached (images do not change; poses do, so
the camera is rebuilt from the keyframe each time).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import cv2
import numpy as np
import torch

from giga.types import Camera, Intrinsics, Keyframe

CANNY_THRESHOLDS = (50, 150)  # on the 8-bit grey render-size image


def render_intrinsics(intrinsics: Intrinsics, render_width: int) -> Intrinsics:
    """The frame's intrinsics scaled to ``render_width`` (no upsampling of narrower frames)."""
    width = min(int(render_width), intrinsics.width)
    height = max(1, round(intrinsics.height * width / intrinsics.width))
    return intrinsics.scaled(width, height)


def resize_depth(depth: np.ndarray, width: int, height: int) -> np.ndarray:
    """Nearest-neighbour resampling: averaging across a depth edge would invent surfaces."""
    if depth.shape == (height, width):
        return depth
    return cv2.resize(depth.astype(np.float32), (width, height), interpolation=cv2.INTER_NEAREST)


@dataclass(frozen=True)
class View:
    """Targets of one keyframe at render size."""

    keyframe_id: int
    camera: Camera  # render-size intrinsics, the keyframe's current pose
    image: torch.Tensor  # [H, W, 3] float in [0, 1]
    depth: torch.Tensor | None  # [H, W] prior depth, 0 where invalid; None without a prior
    edges: torch.Tensor  # [H, W] bool, Canny edges of the image


def _targets(kf: Keyframe, K: Intrinsics, device) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor]:
    image = kf.frame.image
    if image.shape[:2] != (K.height, K.width):
        image = cv2.resize(image, (K.width, K.height), interpolation=cv2.INTER_AREA)
    edges = cv2.Canny(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY), *CANNY_THRESHOLDS) > 0
    depth = None
    if kf.depth is not None and kf.depth.depth.size:
        d = resize_depth(kf.depth.depth, K.width, K.height)
        d = np.where(np.isfinite(d) & (d > 0), d, 0.0).astype(np.float32)
        depth = torch.from_numpy(d).to(device)
    rgb = torch.from_numpy(image).to(device=device, dtype=torch.float32) / 255.0
    return rgb, depth, torch.from_numpy(edges).to(device)


class ViewCache:
    """Render-size targets of the most recently used keyframes (a bounded LRU)."""

    def __init__(self, render_width: int, device, capacity: int = 64):
        self.render_width, self.device, self.capacity = render_width, device, capacity
        self._cache: OrderedDict[int, tuple] = OrderedDict()

    def view(self, kf: Keyframe) -> View:
        K = render_intrinsics(kf.frame.intrinsics, self.render_width)
        if kf.id not in self._cache:
            self._cache[kf.id] = _targets(kf, K, self.device)
            if len(self._cache) > self.capacity:
                self._cache.popitem(last=False)
        self._cache.move_to_end(kf.id)
        rgb, depth, edges = self._cache[kf.id]
        return View(kf.id, Camera(kf.pose, K), rgb, depth, edges)
