"""Points for the map to grow from when there is no depth model (MonoGS's monocular mode).

MonoGS starts a monocular map at a constant depth with noise and seeds later keyframes from the
rendered depth, using the rendered median where the map is not yet opaque. The points go to the
map as the keyframe's landmarks (camera frame, tracker units), on a pixel grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from giga.renderer.renderers import expected_depth
from giga.types import Intrinsics, RenderOutput


@dataclass(frozen=True)
class LandmarkSeeding:
    """With depth=none, the points a new keyframe gives the map (``tracker.landmarks``)."""

    stride: int = 4  # a point every this many pixels of the rendered view, across and down
    # the points' depth where the map renders nothing at all (the first keyframe; MonoGS); elsewhere the
    # rendered depth, or its median where a pixel has none
    initial_depth: float = 2.0
    initial_depth_noise: float = 0.1  # standard deviation of the multiplicative log-normal noise on those depths

    def __post_init__(self) -> None:
        if self.stride < 1 or self.initial_depth <= 0:
            raise ValueError(f"stride >= 1 and initial_depth > 0 are required, got {self.stride}, {self.initial_depth}")


def seed_landmarks(out: RenderOutput | None, K: Intrinsics, seeding: LandmarkSeeding, min_alpha: float,
                   rng: np.random.Generator) -> np.ndarray:
    """[N, 3] float32 camera-frame points, one per ``seeding.stride`` x ``stride`` pixels of the view ``K``."""
    stride = seeding.stride
    v, u = np.mgrid[stride // 2:K.height:stride, stride // 2:K.width:stride].reshape(2, -1)
    z = np.full(len(u), float(seeding.initial_depth))
    if out is not None:
        with torch.no_grad():
            rendered = expected_depth(out, min_alpha).cpu().numpy()
        known = rendered > 0
        if known.any():
            z = np.full(len(u), float(np.median(rendered[known])))
            sampled = rendered[v, u]
            z = np.where(sampled > 0, sampled, z)
    z = z * np.exp(seeding.initial_depth_noise * rng.standard_normal(len(z)))  # MonoGS's depth noise, multiplicative
    return np.stack([(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z], axis=1).astype(np.float32)
