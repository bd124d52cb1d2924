"""Where new map points come from: a keyframe's depth (dense) or its tracker landmarks (sparse).

Depth is resampled to render size and about 1/``subsample`` of its valid pixels back-projected
(the reference's 1/26 at random; here one random pixel per grid cell of that many pixels). The
draw is seeded by the keyframe id, so inserting a keyframe twice proposes the same points. Each
point carries the spacing of the draw around it (the pixel footprint at its depth times the mean
pixel gap between drawn points), which sizes the Gaussians made from it.
Optionally, a dense depth map's invalid pixels (the sky of the synthetic street, which has depth 0)
become points at ``sky_distance`` metres, so the sky is drawn by the map and not by the background;
a depth map with fewer than half of its pixels valid (LiDAR) is sparse, and its invalid pixels are
unknown, not sky. A depth map with any non-finite value, or with no positive value, is
rejected whole with a warning: depth models mark unknown pixels with 0, so NaN or inf means the
prediction is broken. Without depth the tracker's landmarks (camera frame, tracker scale) are used,
as they are or (``fill_landmarks``) as a dense depth map interpolated between them: linear in
inverse depth over their Delaunay triangles, which is exact for planes, and unknown outside their
hull. A few hundred landmarks per keyframe leave most of an image without a Gaussian otherwise.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import numpy as np

from giga.geometry import transform_points
from giga.map.views import render_intrinsics, resize_depth
from giga.types import Intrinsics, Keyframe


class BadDepthWarning(UserWarning):
    """A keyframe's depth or landmarks could not be used; the map did not grow from it."""


@dataclass(frozen=True)
class Points:
    world: np.ndarray  # [N, 3] float64
    pixels: np.ndarray  # [N, 2] int (u, v) at render size (landmarks: their projection, clipped)
    depth: np.ndarray  # [N] camera z
    intrinsics: Intrinsics  # render-size intrinsics
    spacing: np.ndarray  # [N] metres between neighbouring points of the draw, at each point's depth
    depth_map: np.ndarray | None  # [H, W] render-size depth the points were drawn from (None: landmarks)

    def take(self, keep: np.ndarray) -> Points:
        """The points where ``keep`` [N] bool holds."""
        return dataclasses.replace(self, world=self.world[keep], pixels=self.pixels[keep], depth=self.depth[keep],
                                   spacing=self.spacing[keep])


def _bad(kf: Keyframe, why: str) -> None:
    warnings.warn(f"keyframe {kf.id} (frame {kf.frame.index}): {why}; the map does not grow from it",
                  BadDepthWarning, stacklevel=3)


DENSE_FRACTION = 0.5  # a depth map with at least this fraction of valid pixels is dense


def spacing(z: np.ndarray, K: Intrinsics, pixels_per_point: float) -> np.ndarray:
    """[N] metres between neighbouring points at depth ``z`` when one pixel in ``pixels_per_point``
    is drawn: the pixel footprint times the mean gap (in pixels) between drawn ones."""
    return np.sqrt(max(pixels_per_point, 1.0)) * z / (0.5 * (K.fx + K.fy))


def backproject(depth: np.ndarray, K: Intrinsics, subsample: int, rng: np.random.Generator):
    """(pixels [N, 2] (u, v), z [N], camera points [N, 3]) of about 1/subsample of the valid pixels:
    one random pixel in each cell of a grid of cells of ``subsample`` pixels (stratified, so the
    points' pixel patches tile the image where uniform draws would leave a third of it bare)."""
    c = max(1, round(np.sqrt(subsample)))
    H, W = depth.shape
    v0, u0 = np.meshgrid(np.arange(0, H, c), np.arange(0, W, c), indexing="ij")
    v = np.minimum(v0 + rng.integers(0, c, v0.shape), H - 1).ravel()
    u = np.minimum(u0 + rng.integers(0, c, u0.shape), W - 1).ravel()
    valid = depth[v, u] > 0
    if not valid.any():  # a few valid pixels, none drawn: take them all
        v, u = np.nonzero(depth > 0)
    else:
        u, v = u[valid], v[valid]
    z = depth[v, u].astype(np.float64)
    cam = np.stack([(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z], axis=1)
    return np.stack([u, v], axis=1), z, cam


def interpolate_depth(pixels: np.ndarray, z: np.ndarray, width: int, height: int) -> np.ndarray:
    """[H, W] depth between the points (``pixels`` [N, 2] (u, v), ``z`` [N]): linear in 1/z over their
    Delaunay triangles, 0 outside their hull (or everywhere for fewer than 3 points in general position)."""
    from scipy.interpolate import LinearNDInterpolator
    from scipy.spatial import QhullError

    if len(z) < 3:
        return np.zeros((height, width), np.float32)
    v, u = np.mgrid[0:height, 0:width]
    try:
        inverse = LinearNDInterpolator(pixels.astype(np.float64), 1.0 / z, fill_value=0.0)(u, v)
    except QhullError:  # collinear points
        return np.zeros((height, width), np.float32)
    return np.where(inverse > 0, 1.0 / np.maximum(inverse, 1e-12), 0.0).astype(np.float32)


def _dense_points(kf: Keyframe, depth: np.ndarray, K: Intrinsics, subsample: int, seed: int) -> Points:
    pixels, z, cam = backproject(depth, K, subsample, np.random.default_rng([seed, kf.id]))
    return Points(transform_points(kf.pose, cam), pixels, z, K, spacing(z, K, subsample), depth)


def keyframe_points(kf: Keyframe, render_width: int, subsample: int, seed: int,
                    sky_distance: float = 0.0, fill_landmarks: bool = False) -> Points | None:
    """World points proposed by ``kf``, or None (with a ``BadDepthWarning``) when it has none usable.
    ``sky_distance`` > 0 puts the invalid pixels of a dense depth map at that z (metres);
    ``fill_landmarks`` draws from a depth map interpolated between the landmarks."""
    K = render_intrinsics(kf.frame.intrinsics, render_width)
    if kf.depth is not None:
        depth = np.asarray(kf.depth.depth)
        if depth.ndim != 2 or depth.size == 0:
            return _bad(kf, f"depth of shape {depth.shape} is empty or not [H, W]")
        if not np.isfinite(depth).all():
            return _bad(kf, "depth holds NaN or inf")
        depth = resize_depth(depth, K.width, K.height)
        if not (depth > 0).any():
            return _bad(kf, "depth has no positive value")
        if sky_distance > 0 and (depth > 0).mean() >= DENSE_FRACTION:
            depth = np.where(depth > 0, depth, np.float32(sky_distance))
        return _dense_points(kf, depth, K, subsample, seed)
    landmarks = kf.track.landmarks
    if landmarks is None or len(landmarks) == 0:
        return _bad(kf, "no depth and no tracker landmarks")
    cam = np.asarray(landmarks, dtype=np.float64).reshape(-1, 3)
    cam = cam[np.isfinite(cam).all(axis=1) & (cam[:, 2] > 0)]
    if not len(cam):
        return _bad(kf, "no finite landmark in front of the camera")
    u = np.clip(np.rint(K.fx * cam[:, 0] / cam[:, 2] + K.cx), 0, K.width - 1)
    v = np.clip(np.rint(K.fy * cam[:, 1] / cam[:, 2] + K.cy), 0, K.height - 1)
    pixels = np.stack([u, v], axis=1).astype(np.int64)
    if fill_landmarks:
        filled = interpolate_depth(pixels, cam[:, 2], K.width, K.height)
        if (filled > 0).any():
            return _dense_points(kf, filled, K, subsample, seed)
    gap = spacing(cam[:, 2], K, K.width * K.height / len(cam))
    return Points(transform_points(kf.pose, cam), pixels, cam[:, 2], K, gap, None)
