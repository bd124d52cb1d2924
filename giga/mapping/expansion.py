"""Where new map points come from: a keyframe's depth (dense) or its tracker landmarks (sparse).

Depth is resampled to render size and a random 1/``subsample`` of its valid pixels back-projected
(the reference's 1/26). The draw is seeded by the keyframe id, so inserting a keyframe twice
proposes the same points. A depth map with any non-finite value, or with no positive value, is
rejected whole with a warning: depth models mark unknown pixels with 0, so NaN or inf means the
prediction is broken. Without depth the tracker's landmarks (camera frame, tracker scale) are used.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from giga.geometry import transform_points
from giga.mapping.views import render_intrinsics, resize_depth
from giga.types import Intrinsics, Keyframe


class BadDepthWarning(UserWarning):
    """A keyframe's depth or landmarks could not be used; the map did not grow from it."""


@dataclass(frozen=True)
class Points:
    world: np.ndarray  # [N, 3] float64
    pixels: np.ndarray  # [N, 2] int (u, v) at render size (landmarks: their projection, clipped)
    depth: np.ndarray  # [N] camera z
    intrinsics: Intrinsics  # render-size intrinsics


def _bad(kf: Keyframe, why: str) -> None:
    warnings.warn(f"keyframe {kf.id} (frame {kf.frame.index}): {why}; the map does not grow from it",
                  BadDepthWarning, stacklevel=3)


def backproject(depth: np.ndarray, K: Intrinsics, subsample: int, rng: np.random.Generator):
    """(pixels [N, 2] (u, v), z [N], camera points [N, 3]) of a random 1/subsample of the valid pixels."""
    v, u = np.nonzero(depth > 0)
    n = max(1, int(np.ceil(len(u) / subsample)))
    pick = np.sort(rng.choice(len(u), size=min(n, len(u)), replace=False))
    u, v = u[pick], v[pick]
    z = depth[v, u].astype(np.float64)
    cam = np.stack([(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z], axis=1)
    return np.stack([u, v], axis=1), z, cam


def keyframe_points(kf: Keyframe, render_width: int, subsample: int, seed: int) -> Points | None:
    """World points proposed by ``kf``, or None (with a ``BadDepthWarning``) when it has none usable."""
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
        pixels, z, cam = backproject(depth, K, subsample, np.random.default_rng([seed, kf.id]))
        return Points(transform_points(kf.pose, cam), pixels, z, K)
    landmarks = kf.track.landmarks
    if landmarks is None or len(landmarks) == 0:
        return _bad(kf, "no depth and no tracker landmarks")
    cam = np.asarray(landmarks, dtype=np.float64).reshape(-1, 3)
    cam = cam[np.isfinite(cam).all(axis=1) & (cam[:, 2] > 0)]
    if not len(cam):
        return _bad(kf, "no finite landmark in front of the camera")
    u = np.clip(np.rint(K.fx * cam[:, 0] / cam[:, 2] + K.cx), 0, K.width - 1)
    v = np.clip(np.rint(K.fy * cam[:, 1] / cam[:, 2] + K.cy), 0, K.height - 1)
    return Points(transform_points(kf.pose, cam), np.stack([u, v], axis=1).astype(np.int64), cam[:, 2], K)


def level_of_points(distance: np.ndarray, bands: np.ndarray, slack: float) -> list[np.ndarray]:
    """Per level, [N] bool: the points a level takes, its band [r_{l-1}, r_l) widened by ``slack``
    (a fraction) on both sides so neighbouring levels overlap at the switch distance."""
    lo = np.concatenate([[0.0], bands]) * (1.0 - slack)
    hi = np.concatenate([bands, [np.inf]]) * (1.0 + slack)
    return [(distance >= a) & (distance < b) for a, b in zip(lo, hi, strict=True)]
