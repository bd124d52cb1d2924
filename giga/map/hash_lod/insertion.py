"""How a keyframe grows the hash map: the insertion strategy (``map.insertion``).

In the manner of gsplat's ``Strategy``, the settings and the decisions they drive are one
dataclass that the map calls at each keyframe: ``propose`` draws the keyframe's candidate points,
``uncovered`` keeps those the map does not already draw (with ``coverage_alpha`` > 0: where the map,
rendered from the keyframe, is thinner than that alpha or lies more than ``COVERAGE_DEPTH`` behind
the point, MonoGS's silhouette rule), and ``start`` says where a new anchor's Gaussians begin (the
reference's zero offsets and voxel-size scales, or with ``patch_offsets`` on the pixels around the
point that made it, ``giga.map.hash_lod.patches``). The map keeps what is its own: the levels, the
hash tables that deduplicate voxels, and the parameters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from giga.map.expansion import Points, keyframe_points
from giga.map.hash_lod.patches import pixel_patches
from giga.types import Keyframe

COVERAGE_DEPTH = 0.2  # a point this much (relative) in front of the rendered surface is new


@dataclass(frozen=True)
class AnchorStart:
    """Where new anchors' Gaussians start; None: the map's defaults (the voxel size, zero offsets, grey)."""

    log_scale: np.ndarray | None = None  # [n, 6]: 3 of the offsets, 3 bounding the Gaussians' scales
    offsets: np.ndarray | None = None  # [n, k, 3] in units of the offset scale
    colors: np.ndarray | None = None  # [n, k, 3] in [0, 1]


@dataclass(frozen=True)
class Insertion:
    """Where a keyframe adds to the map and how a new anchor starts (``map.insertion``)."""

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

    def propose(self, keyframe: Keyframe, render_width: int, seed: int) -> Points | None:
        """The keyframe's candidate points (None: it has no usable depth or landmarks)."""
        return keyframe_points(keyframe, render_width, self.pixel_subsample, seed, self.sky_distance,
                               self.fill_landmarks)

    @property
    def tests_coverage(self) -> bool:
        """Whether ``uncovered`` is asked (it needs a render of the map from the keyframe)."""
        return self.coverage_alpha > 0

    def uncovered(self, points: Points, alpha: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """[N] bool: the points the map, rendered from their keyframe (``alpha`` and alpha-weighted
        ``depth``, at render size), draws thinner than ``coverage_alpha`` or behind them."""
        u, v = points.pixels[:, 0], points.pixels[:, 1]
        drawn = alpha[v, u]
        seen = depth[v, u] / np.maximum(drawn, 1e-6)
        return (drawn < self.coverage_alpha) | (points.depth < (1.0 - COVERAGE_DEPTH) * seen)

    def start(self, points: Points, new: np.ndarray, centres: np.ndarray, voxel_size: float, k: int,
              keyframe: Keyframe, image: np.ndarray | None) -> AnchorStart:
        """How the anchors at ``centres`` [n, 3], made by ``points`` rows ``new`` [n], start; with
        ``patch_offsets``, their k Gaussians on the pixel patches of ``image`` around those points."""
        if not self.patch_offsets:
            return AnchorStart()
        K, spacing = points.intrinsics, points.spacing[new]
        footprint = points.depth[new] / (0.5 * (K.fx + K.fy))  # metres per pixel
        # pixels between a patch's cells: patches twice the area a point is drawn for, so that the
        # jitter of the stratified draw leaves no holes between them
        gap = np.maximum(spacing / footprint * np.sqrt(2.0 / k), 1.0)
        world, colors = pixel_patches(points.pixels[new], points.depth[new], points.depth_map, image, K,
                                      keyframe.pose, k, gap)
        offset_scale = np.maximum(spacing, voxel_size)
        # decoded scale = exp(scaling[3:]) * sigmoid(~0): 0.6 of a gap, neighbours overlap a little
        log_scale = np.log(np.stack([offset_scale, 1.2 * gap * footprint], axis=1)).repeat(3, axis=1)
        return AnchorStart(log_scale, (world - centres[:, None]) / offset_scale[:, None, None], colors)


def level_of_points(distance: np.ndarray, bands: np.ndarray, slack: float) -> list[np.ndarray]:
    """Per level, [N] bool: the points a level takes, its band [r_{l-1}, r_l) widened by ``slack``
    (a fraction) on both sides so neighbouring levels overlap at the switch distance."""
    lo = np.concatenate([[0.0], bands]) * (1.0 - slack)
    hi = np.concatenate([bands, [np.inf]]) * (1.0 + slack)
    return [(distance >= a) & (distance < b) for a, b in zip(lo, hi, strict=True)]
