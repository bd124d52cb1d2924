"""Where a keyframe adds anchors to the hash map: the settings (``map.insertion``) and each level's points."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Insertion:
    """Where a keyframe adds to the map (``map.insertion``)."""

    pixel_subsample: int = 26  # new anchors from 1 in this many valid depth pixels
    # giga's, not the paper's (map=hash_lod_cpu has it): a new anchor's Gaussians start on the pixels around the
    # one that made it, about as wide as their gap (false: zero offsets and the voxel size as every scale, the
    # reference's)
    patch_offsets: bool = False
    # > 0: a keyframe adds points only where the map renders thinner than this alpha (0: every new voxel, the paper)
    coverage_alpha: float = 0.0
    # depth=none: draw from a depth map interpolated between the tracker's landmarks (false: the landmarks)
    fill_landmarks: bool = True
    # metres: invalid pixels of a dense depth map (the synthetic sky) become points this far; 0: off
    sky_distance: float = 1000.0

    def __post_init__(self) -> None:
        if self.pixel_subsample < 1 or not 0 <= self.coverage_alpha <= 1 or self.sky_distance < 0:
            raise ValueError(f"pixel_subsample >= 1, 0 <= coverage_alpha <= 1 and sky_distance >= 0 are required, "
                             f"got {self.pixel_subsample}, {self.coverage_alpha}, {self.sky_distance}")


def level_of_points(distance: np.ndarray, bands: np.ndarray, slack: float) -> list[np.ndarray]:
    """Per level, [N] bool: the points a level takes, its band [r_{l-1}, r_l) widened by ``slack``
    (a fraction) on both sides so neighbouring levels overlap at the switch distance."""
    lo = np.concatenate([[0.0], bands]) * (1.0 - slack)
    hi = np.concatenate([bands, [np.inf]]) * (1.0 + slack)
    return [(distance >= a) & (distance < b) for a, b in zip(lo, hi, strict=True)]
