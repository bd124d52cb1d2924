"""Level-of-detail selection: which anchors a camera decodes (the paper's mask equation).

Level l (0-based here, 1-based in the paper) is used for anchors at camera distance
r_{l-1} <= d < r_l, with r_{-1} = 0 and r_{m-1} = infinity, and only when the anchor's own level is
l and it is visible. Visibility is a sphere-frustum test with a radius that bounds every Gaussian
the anchor can decode (furthest offset plus three times the largest scale), so culling never cuts
a Gaussian that would reach the image.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from giga.errors import ConfigError


@dataclass(frozen=True)
class LevelsOfDetail:
    """The map's levels (``map.lod``): a voxel size each, and the camera distances between them."""

    voxel_sizes: tuple[float, ...] = (0.1, 0.25, 1.0, 5.0, 25.0)  # metres per level, fine to coarse
    bands: tuple[float, ...] = (20.0, 40.0, 80.0, 160.0)  # camera-distance switches between levels, metres
    levels: int | None = None  # use the first `levels` voxel sizes and the first levels-1 bands (None: all)
    band_slack: float = 0.05  # a level takes points up to this share (0.05: 5 %) outside its band

    def used(self) -> tuple[list[float], list[float]]:
        """Voxel sizes and bands of the levels in use, validated."""
        sizes, bands = [float(v) for v in self.voxel_sizes], [float(b) for b in self.bands]
        if self.levels is not None:
            if not 1 <= self.levels <= len(sizes):
                raise ConfigError(f"map.lod.levels={self.levels} must be between 1 and "
                                  f"len(map.lod.voxel_sizes)={len(sizes)}")
            sizes, bands = sizes[:self.levels], bands[:self.levels - 1]
        if not sizes or min(sizes) <= 0:
            raise ConfigError(f"map.lod.voxel_sizes must be positive, got {sizes}")
        if len(bands) != len(sizes) - 1:
            raise ConfigError(f"map.lod.bands needs one fewer entry than map.lod.voxel_sizes ({len(sizes) - 1}), "
                              f"got {bands}")
        if bands and (min(bands) <= 0 or any(b >= c for b, c in zip(bands, bands[1:], strict=False))):
            raise ConfigError(f"map.lod.bands must be positive and increasing, got {bands}")
        if not 0 <= self.band_slack < 1:
            raise ConfigError(f"map.lod.band_slack must be in [0, 1), got {self.band_slack}")
        return sizes, bands


def band_index(distance: torch.Tensor, bands: torch.Tensor) -> torch.Tensor:
    """[N] distances -> [N] int64 level whose band holds each distance; bands [m-1] ascending."""
    return torch.bucketize(distance, bands, right=True)


def lod_mask(distance: torch.Tensor, level: torch.Tensor, bands: torch.Tensor) -> torch.Tensor:
    """mask' of the paper: the anchor's level is the one of its distance band. [N] bool."""
    return band_index(distance, bands) == level
