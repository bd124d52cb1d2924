"""Keypoints of a keyframe whose 3D point is known: from its depth map, else from the tracker's landmarks.

With a depth map, the keyframe's own ORB keypoints get the depth under them, except those on a
depth edge (a corner's pixel often holds the wall behind the corner). With ``depth=none``
the tracker's triangulated landmarks (camera frame, tracker units) are projected into the image
and described with ORB there, so they can be matched like any keypoint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from giga.loop.features import KeyframeFeatures, OrbSettings, describe_orb
from giga.types import Intrinsics, Keyframe

EDGE_DEPTH_RATIO = 0.05  # a keypoint whose 3x3 depth neighbourhood spans more than this (relative) is on an edge


@dataclass(frozen=True)
class Structure:
    features: KeyframeFeatures  # keypoints with a known 3D point, and their descriptors
    points: np.ndarray  # [N, 3] in the keyframe's camera frame
    is_metric: bool
    source: str  # "depth" | "landmarks"


@dataclass(frozen=True)
class LoopView:
    """What verification needs of a keyframe, made once when it is added: the loop database keeps
    this for every keyframe instead of its pixels."""

    intrinsics: Intrinsics
    features: KeyframeFeatures  # all of its ORB features
    structure: Structure | None  # those with a 3D point; None without depth or landmarks


def keyframe_structure(kf: Keyframe, features: KeyframeFeatures, orb: OrbSettings, max_depth: float,
                       edge_ratio: float = EDGE_DEPTH_RATIO) -> Structure | None:
    """The 3D points ``kf`` offers (depth-map values up to ``max_depth``, off depth edges), or None."""
    K = kf.frame.intrinsics
    if kf.depth is not None:
        depth = kf.depth.depth
        xy = features.keypoints
        sx, sy = depth.shape[1] / K.width, depth.shape[0] / K.height  # depth maps may be smaller than the image
        u = np.clip(np.round((xy[:, 0] + 0.5) * sx - 0.5).astype(int), 0, depth.shape[1] - 1)
        v = np.clip(np.round((xy[:, 1] + 0.5) * sy - 0.5).astype(int), 0, depth.shape[0] - 1)
        z = depth[v, u].astype(np.float64)
        # corners often sit on depth edges, where the pixel's depth may be the wall behind the corner
        keep = np.flatnonzero(np.isfinite(z) & (z > 0) & (z <= max_depth) & ~on_depth_edge(depth, u, v, edge_ratio))
        z, xy = z[keep], xy[keep].astype(np.float64)
        points = np.stack([(xy[:, 0] - K.cx) / K.fx * z, (xy[:, 1] - K.cy) / K.fy * z, z], 1)
        subset = KeyframeFeatures(features.keypoints[keep], features.descriptors[keep])
        return Structure(subset, points, bool(kf.depth.is_metric), "depth")
    landmarks = kf.track.landmarks
    if landmarks is None or not len(landmarks):
        return None
    lm = np.asarray(landmarks, np.float64).reshape(-1, 3)
    lm = lm[np.isfinite(lm).all(1) & (lm[:, 2] > 0)]
    uv = np.stack([K.fx * lm[:, 0] / lm[:, 2] + K.cx, K.fy * lm[:, 1] / lm[:, 2] + K.cy], 1)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] <= K.width - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= K.height - 1)
    described, kept = describe_orb(kf.frame.image, uv[inside], orb)
    return Structure(described, lm[inside][kept], False, "landmarks")


def on_depth_edge(depth: np.ndarray, u: np.ndarray, v: np.ndarray, ratio: float = EDGE_DEPTH_RATIO) -> np.ndarray:
    """[N] bool: the 3x3 depth neighbourhood of pixel (u, v) spans more than ``ratio`` (or holds no depth)."""
    d = np.where(np.isfinite(depth) & (depth > 0), depth, 0.0).astype(np.float64)
    h, w = d.shape
    near, far = np.full(len(u), np.inf), np.zeros(len(u))
    for dv in (-1, 0, 1):
        for du in (-1, 0, 1):
            z = d[np.clip(v + dv, 0, h - 1), np.clip(u + du, 0, w - 1)]
            near, far = np.minimum(near, z), np.maximum(far, z)
    return ~(far <= near * (1 + ratio))
