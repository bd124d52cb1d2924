"""SIFT and ORB through OpenCV: no weights, fast, the classical baselines."""

from __future__ import annotations

import cv2
import numpy as np

from giga.tracking.features.base import FeatureBackend, Features, empty_matches, to_gray


class _OpenCVBackend(FeatureBackend):
    """Detect-and-describe with an OpenCV feature, Lowe ratio test plus mutual check."""

    norm: int = cv2.NORM_L2

    def __init__(self, ratio: float):
        if not 0 < ratio <= 1:
            raise ValueError(f"ratio must be in (0, 1], got {ratio}")
        self.ratio = ratio
        self.matcher = cv2.BFMatcher(self.norm)

    def _detector(self):
        raise NotImplementedError

    def extract(self, image: np.ndarray) -> Features:
        gray = to_gray(image)
        keypoints, descriptors = self._detector().detectAndCompute(gray, None)
        xy = np.array([k.pt for k in keypoints], dtype=np.float32).reshape(-1, 2)
        scores = np.array([k.response for k in keypoints], dtype=np.float32)
        return Features(xy, descriptors, (gray.shape[1], gray.shape[0]), scores)

    def match(self, a: Features, b: Features) -> np.ndarray:
        if len(a) < 2 or len(b) < 2 or a.descriptors is None or b.descriptors is None:
            return empty_matches()
        forward = self._ratio_matches(a.descriptors, b.descriptors)
        backward = self._ratio_matches(b.descriptors, a.descriptors)
        mutual = {(i, j) for i, j in forward} & {(i, j) for j, i in backward}
        return np.array(sorted(mutual), dtype=np.int64).reshape(-1, 2)

    def _ratio_matches(self, da, db) -> list[tuple[int, int]]:
        out = []
        for pair in self.matcher.knnMatch(da, db, k=2):
            if len(pair) == 2 and pair[0].distance < self.ratio * pair[1].distance:
                out.append((pair[0].queryIdx, pair[0].trainIdx))
        return out


class SIFTFeatures(_OpenCVBackend):
    """OpenCV SIFT with ``max_keypoints`` strongest features."""

    norm = cv2.NORM_L2

    def __init__(self, max_keypoints: int = 2048, ratio: float = 0.8, contrast_threshold: float = 0.02):
        super().__init__(ratio)
        self.max_keypoints, self.contrast_threshold = max_keypoints, contrast_threshold

    def _detector(self):
        return cv2.SIFT_create(nfeatures=self.max_keypoints, contrastThreshold=self.contrast_threshold)


class ORBFeatures(_OpenCVBackend):
    """OpenCV ORB (binary descriptors, Hamming distance)."""

    norm = cv2.NORM_HAMMING

    def __init__(self, max_keypoints: int = 3000, ratio: float = 0.8, fast_threshold: int = 10):
        super().__init__(ratio)
        self.max_keypoints, self.fast_threshold = max_keypoints, fast_threshold

    def _detector(self):
        return cv2.ORB_create(nfeatures=self.max_keypoints, fastThreshold=self.fast_threshold)
