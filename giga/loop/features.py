"""ORB keypoints and descriptors for loop closure: one extraction per keyframe, shared by the
vocabulary (training and queries) and the geometric check.

The reference extracts 500 ORB features on half-size images. Half of a small image (the embedded
synthetic street is 480 px wide) leaves too few features for a reliable word histogram, so the
image is halved only down to ``min_width`` pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class OrbSettings:
    """ORB features of a keyframe, for its words and its verification (``loop.orb``)."""

    n_features: int = 500  # at most this many per keyframe (authors: 500)
    scale: float = 0.5  # images are resized by this factor (authors: half size) ...
    min_width: int = 480  # ... but never below this width (nor enlarged): small images keep enough features
    fast_threshold: int = 20  # FAST corner threshold (intensity difference, 0-255), OpenCV's default
    # pyramid levels (OpenCV's default 8 verifies fewer pairs and worse loop poses: docs/benchmarks.md,
    # "Loop verification")
    n_levels: int = 3

    def __post_init__(self) -> None:
        if self.n_features < 10 or not 0 < self.scale <= 1 or self.min_width < 32 or self.n_levels < 1:
            raise ValueError(f"loop ORB settings need n_features >= 10, 0 < scale <= 1, min_width >= 32 and "
                             f"n_levels >= 1, got {self}")


@dataclass(frozen=True)
class KeyframeFeatures:
    """ORB features of one image; keypoints in pixels of the full-resolution image."""

    keypoints: np.ndarray  # [N, 2] float32 (x, y)
    descriptors: np.ndarray  # [N, 32] uint8 (256 bits)

    def __len__(self) -> int:
        return int(self.keypoints.shape[0])


def working_scale(width: int, settings: OrbSettings) -> float:
    return min(1.0, max(settings.scale, settings.min_width / width))


def extract_orb(image: np.ndarray, settings: OrbSettings = OrbSettings()) -> KeyframeFeatures:
    """ORB of an RGB or grey image, at the working scale."""
    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    s = working_scale(gray.shape[1], settings)
    small = gray if s == 1.0 else cv2.resize(gray, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
    orb = cv2.ORB_create(nfeatures=settings.n_features, fastThreshold=settings.fast_threshold,
                         nlevels=settings.n_levels)
    keypoints, descriptors = orb.detectAndCompute(small, None)
    if descriptors is None or not keypoints:
        return KeyframeFeatures(np.zeros((0, 2), np.float32), np.zeros((0, 32), np.uint8))
    xy = np.array([k.pt for k in keypoints], dtype=np.float32)
    xy = (xy + 0.5) / s - 0.5  # pixel centres of both grids aligned
    return KeyframeFeatures(xy, np.ascontiguousarray(descriptors, dtype=np.uint8))


def describe_orb(image: np.ndarray, xy: np.ndarray,
                 settings: OrbSettings = OrbSettings()) -> tuple[KeyframeFeatures, np.ndarray]:
    """ORB descriptors at given full-resolution pixels ``xy`` [N, 2]; returns them and the indices kept
    (OpenCV drops points too close to the border)."""
    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    s = working_scale(gray.shape[1], settings)
    small = gray if s == 1.0 else cv2.resize(gray, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
    small_xy = (np.asarray(xy, np.float64) + 0.5) * s - 0.5
    angles = _intensity_centroid_angles(small, small_xy)
    keypoints = [cv2.KeyPoint(float(x), float(y), 31.0, float(a), 0, 0, i)
                 for i, ((x, y), a) in enumerate(zip(small_xy, angles, strict=True))]
    keypoints, descriptors = cv2.ORB_create(edgeThreshold=31, patchSize=31).compute(small, keypoints)
    if descriptors is None or not keypoints:
        return KeyframeFeatures(np.zeros((0, 2), np.float32), np.zeros((0, 32), np.uint8)), np.zeros(0, np.int64)
    kept = np.array([k.class_id for k in keypoints], np.int64)
    return KeyframeFeatures(np.asarray(xy, np.float32)[kept], np.ascontiguousarray(descriptors)), kept


PATCH_RADIUS = 15  # ORB's 31 px patch


def _intensity_centroid_angles(gray: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """[N] degrees: ORB's orientation (the patch's intensity centroid); OpenCV computes it only for the
    keypoints it detects itself."""
    r = PATCH_RADIUS
    padded = np.pad(gray.astype(np.float32), r, mode="edge")
    dy, dx = np.mgrid[-r:r + 1, -r:r + 1]
    disc = dx**2 + dy**2 <= r * r
    dx, dy = dx[disc], dy[disc]
    u = np.clip(np.round(xy[:, 0]).astype(int), 0, gray.shape[1] - 1) + r
    v = np.clip(np.round(xy[:, 1]).astype(int), 0, gray.shape[0] - 1) + r
    patches = padded[v[:, None] + dy[None], u[:, None] + dx[None]]  # [N, disc pixels]
    return np.degrees(np.arctan2(patches @ dy, patches @ dx)) % 360.0
