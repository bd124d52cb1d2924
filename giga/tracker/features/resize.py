"""``resize_max``, shared by every backend: extract on a smaller image, report original pixels.

Extraction cost grows with the pixel count while pose accuracy at KITTI size barely does, so a
backend may work on a downscaled copy; its keypoints are mapped back so that ``Features`` always
speak the caller's pixel coordinates.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np

if TYPE_CHECKING:
    import torch

CPU_RESIZE_MAX = 800  # the longer side features are extracted at on a CPU with resize_max: auto


def check_resize_max(resize_max: int | str | None, device: torch.device | None = None) -> int | None:
    """The longer side to extract at (None: full size); "auto" is ``CPU_RESIZE_MAX`` on a CPU, full size on CUDA."""
    if resize_max == "auto" and device is not None:
        return CPU_RESIZE_MAX if device.type == "cpu" else None
    if resize_max is not None and (isinstance(resize_max, str) or int(resize_max) != resize_max or resize_max < 16):
        raise ValueError(f"resize_max must be null or an integer >= 16 (the longer image side), got {resize_max}")
    return None if resize_max is None else int(resize_max)


def downscale(image: np.ndarray, resize_max: int | None) -> tuple[np.ndarray, np.ndarray]:
    """The image with its longer side at most ``resize_max`` (area-averaged) and the (sx, sy) applied.

    Images already small enough are passed through: upsampling adds cost and no information.
    """
    h, w = image.shape[:2]
    if resize_max is None or max(h, w) <= resize_max:
        return image, np.ones(2)
    factor = resize_max / max(h, w)
    size = (max(1, round(w * factor)), max(1, round(h * factor)))
    return cv2.resize(image, size, interpolation=cv2.INTER_AREA), np.array([size[0] / w, size[1] / h])


def to_original(xy: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """[N, 2] float32 keypoints of the downscaled image in the original one (pixel centres coincide)."""
    return ((xy.reshape(-1, 2) + 0.5) / scale - 0.5).astype(np.float32)
