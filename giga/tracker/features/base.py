"""Feature backends of the DF-VO tracker: extract once per frame, match a pair.

The tracker keeps the previous frame's ``Features`` and matches the new frame against them, so
each frame is extracted exactly once (the reference implementation extracts both frames again at
every step).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Features:
    """Keypoints of one image and whatever the backend needs to match them."""

    keypoints: np.ndarray  # [N, 2] float32 pixel coordinates (x, y)
    descriptors: Any  # [N, D]: uint8 numpy (ORB), float32 numpy (SIFT) or a torch tensor (learned)
    image_size: tuple[int, int]  # (width, height) of the image they came from
    scores: np.ndarray | None = None  # [N] detector response

    def __len__(self) -> int:
        return int(self.keypoints.shape[0])


class FeatureBackend(ABC):
    """Detects, describes and matches keypoints. Stateless between calls."""

    @abstractmethod
    def extract(self, image: np.ndarray) -> Features:
        """Features of an ``[H, W, 3]`` uint8 RGB image."""

    @abstractmethod
    def match(self, a: Features, b: Features) -> np.ndarray:
        """``[M, 2]`` int64 index pairs ``(i in a, j in b)`` of mutual matches."""

    def describe(self) -> str:
        return type(self).__name__


def empty_matches() -> np.ndarray:
    return np.zeros((0, 2), dtype=np.int64)


def to_gray(image: np.ndarray) -> np.ndarray:
    import cv2

    return image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
