"""SIFT and ORB through OpenCV: no weights, fast, the classical baselines.

Matching computes the whole distance matrix once and reads the forward ratio test and the mutual
check off it; two ``knnMatch`` passes (one per direction) cost 3-5x as much at 2048-3000 keypoints.
"""

from __future__ import annotations

import cv2
import numpy as np

from giga.tracker.features.base import FeatureBackend, Features, empty_matches, to_gray
from giga.tracker.features.resize import check_resize_max, downscale, to_original

HAMMING_BLOCK = 32  # rows of a per block: the uint64 temporaries stay in the L2 cache


class _OpenCVBackend(FeatureBackend):
    """Detect-and-describe with an OpenCV feature, Lowe ratio test plus mutual check."""

    max_keypoints: int

    def __init__(self, ratio: float, resize_max: int | None):
        if not 0 < ratio <= 1:
            raise ValueError(f"ratio must be in (0, 1], got {ratio}")
        self.ratio = ratio
        self.resize_max = check_resize_max(resize_max)

    def _detector(self):
        raise NotImplementedError

    def _distances(self, da: np.ndarray, db: np.ndarray) -> tuple[np.ndarray, float]:
        """[N, M] distances, and the ratio to apply to them (squared for squared distances)."""
        raise NotImplementedError

    def extract(self, image: np.ndarray) -> Features:
        gray = to_gray(image)
        small, scale = downscale(gray, self.resize_max)
        keypoints, descriptors = self._detector().detectAndCompute(small, None)
        xy = to_original(np.array([k.pt for k in keypoints], dtype=np.float32), scale)
        scores = np.array([k.response for k in keypoints], dtype=np.float32)
        if len(scores) > self.max_keypoints:  # OpenCV keeps every keypoint tied at the cut
            keep = np.sort(np.argsort(-scores, kind="stable")[:self.max_keypoints])
            xy, descriptors, scores = xy[keep], descriptors[keep], scores[keep]
        return Features(xy, descriptors, (gray.shape[1], gray.shape[0]), scores)

    def match(self, a: Features, b: Features) -> np.ndarray:
        if len(a) < 2 or len(b) < 2 or a.descriptors is None or b.descriptors is None:
            return empty_matches()
        distances, ratio = self._distances(a.descriptors, b.descriptors)
        return ratio_mutual_matches(distances, ratio)

    def describe(self) -> str:
        return f"{type(self).__name__}(resize_max={self.resize_max})"


def ratio_mutual_matches(d: np.ndarray, ratio: float) -> np.ndarray:
    """[M, 2] pairs (i, j): j is i's nearest, ``ratio`` times closer than its second, and no row is closer to j.

    A column claimed by two rows at the same distance is ambiguous and dropped.
    """
    rows = np.arange(d.shape[0])
    best = d.argmin(1)  # [N]
    d1 = d[rows, best]
    column_min = d.min(0)  # [M]
    d[rows, best] = np.iinfo(d.dtype).max if d.dtype.kind in "iu" else np.inf  # d is a temporary: mask in place
    d2 = d.min(1)
    keep = (d1 < ratio * d2) & (d1 <= column_min[best])
    i, j = rows[keep], best[keep]
    _, first, count = np.unique(j, return_index=True, return_counts=True)
    unique = np.sort(first[count == 1])  # i is increasing, so this keeps the pairs ordered by i
    return np.stack([i[unique], j[unique]], axis=1).astype(np.int64)


def squared_l2(da: np.ndarray, db: np.ndarray) -> np.ndarray:
    """[N, M] float32 squared L2 distances by one matrix product."""
    d = da @ db.T
    d *= -2
    d += np.einsum("ij,ij->i", da, da)[:, None]
    d += np.einsum("ij,ij->i", db, db)[None]
    return np.maximum(d, 0, out=d)


def hamming(da: np.ndarray, db: np.ndarray) -> np.ndarray:
    """[N, M] uint16 Hamming distances of packed binary descriptors ([N, B] uint8, B a multiple of 8)."""
    a = np.ascontiguousarray(da).view(np.uint64)  # [N, B/8]
    b = np.ascontiguousarray(np.ascontiguousarray(db).view(np.uint64).T)  # [B/8, M]
    out = np.empty((a.shape[0], b.shape[1]), np.uint16)  # 256 bits do not fit uint8
    tmp = np.empty((HAMMING_BLOCK, b.shape[1]), np.uint64)
    count = np.empty((HAMMING_BLOCK, b.shape[1]), np.uint8)
    for start in range(0, a.shape[0], HAMMING_BLOCK):
        block = a[start:start + HAMMING_BLOCK]
        n, acc = block.shape[0], out[start:start + HAMMING_BLOCK]
        acc[:] = 0
        for word in range(b.shape[0]):
            np.bitwise_xor(block[:, word:word + 1], b[word][None], out=tmp[:n])
            acc += np.bitwise_count(tmp[:n], out=count[:n])
    return out


class SIFTFeatures(_OpenCVBackend):
    """OpenCV SIFT with ``max_keypoints`` strongest features."""

    def __init__(
        self,
        max_keypoints: int = 2048,  # the strongest SIFT keypoints kept per image (by detector response)
        ratio: float = 0.8,  # Lowe ratio test on L2 distances: the nearest must be this much closer than the second
        # OpenCV's; lower finds more keypoints, slower, no better pose (docs/benchmarks.md, "Feature backends")
        contrast_threshold: float = 0.04,
        # extract at this longer image side (null: full size, slower, no more accurate; docs/benchmarks.md,
        # "Feature backends"); keypoints stay in frame pixels
        resize_max: int | None = 720,
    ):
        super().__init__(ratio, resize_max)
        self.max_keypoints, self.contrast_threshold = max_keypoints, contrast_threshold

    def _detector(self):
        return cv2.SIFT_create(nfeatures=self.max_keypoints, contrastThreshold=self.contrast_threshold)

    def _distances(self, da, db):
        return squared_l2(da, db), self.ratio**2


class ORBFeatures(_OpenCVBackend):
    """OpenCV ORB (binary descriptors, Hamming distance).

    ``n_levels`` defaults to 4 pyramid levels, not OpenCV's 8: coarse-level keypoints are imprecise.
    On KITTI 06 (frames i, i+3, 48 pairs, E by RANSAC at 0.5 px) the rotation error exceeds 0.5 deg
    on 2 pairs with 4 levels against 6 with 8; 1 level is better still there but fails at 8-frame
    gaps, where the scale change needs the pyramid.
    """

    def __init__(
        self,
        max_keypoints: int = 3000,  # the strongest ORB keypoints kept per image (by detector response)
        ratio: float = 0.8,  # ratio test on Hamming distances: the nearest must be this much closer than the second
        fast_threshold: int = 10,  # FAST corner threshold (intensity difference) of OpenCV's ORB detector
        n_levels: int = 4,  # pyramid levels (scale 1.2 each): fewer, finer keypoints than OpenCV's 8
        # extract at this longer image side (null: full size); keypoints stay in frame pixels
        resize_max: int | None = None,
    ):
        super().__init__(ratio, resize_max)
        self.max_keypoints, self.fast_threshold, self.n_levels = max_keypoints, fast_threshold, n_levels

    def _detector(self):
        return cv2.ORB_create(nfeatures=self.max_keypoints, fastThreshold=self.fast_threshold, nlevels=self.n_levels)

    def _distances(self, da, db):
        return hamming(da, db), self.ratio
