"""MonoGS's keyframe rule on what a renderer can tell: how much of the view the map covers.

MonoGS makes a keyframe when the camera moved far relative to the scene's median depth, or when
it moved somewhat and the view's overlap with the last keyframe fell. Without per-Gaussian
visibility from the rasteriser, the overlap is measured as the fraction of the tracked view that
the map renders opaque: new, unmapped scenery lowers it. ``max_interval`` frames make a keyframe
in any case, so a static view still gets mapped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from giga.geometry import relative


@dataclass(frozen=True)
class OverlapGate:
    """MonoGS's keyframe rule (``tracker.keyframes``); moves are in median scene depths (1 where unknown)."""

    # MonoGS kf_overlap: a view the map covers less than this makes a keyframe once it moved min_translation
    min_overlap: float = 0.9
    # MonoGS kf_translation: a move past this many median depths makes a keyframe in any case (0: off)
    translation: float = 0.08
    min_translation: float = 0.05  # MonoGS kf_min_translation: past this many median depths, low overlap makes one
    max_interval: int = 10  # a keyframe in any case this many frames after the last one (0: off)

    def __post_init__(self) -> None:
        if not 0 <= self.min_overlap <= 1 or self.translation < 0 or self.min_translation < 0 or self.max_interval < 0:
            raise ValueError("0 <= min_overlap <= 1 and non-negative translations and interval are required")

    def reason(self, overlap: float, pose: np.ndarray, keyframe_pose: np.ndarray | None, median_depth: float,
               frames_since: int) -> str | None:
        """Why this frame is a keyframe ("first", "translation", "overlap", "interval"), or None."""
        if keyframe_pose is None:
            return "first"
        moved = float(np.linalg.norm(relative(keyframe_pose, pose)[:3, 3]))
        scene = median_depth if np.isfinite(median_depth) and median_depth > 0 else 1.0
        if self.translation > 0 and moved > self.translation * scene:
            return "translation"
        if overlap < self.min_overlap and moved > self.min_translation * scene:
            return "overlap"
        if 0 < self.max_interval <= frames_since:
            return "interval"
        return None
