"""Moving images and depth maps between a frame's resolution and a depth network's.

Networks run at their own input size; giga hands every component depth at the frame's size, in
metres. Depth is resampled with validity weights so that holes (0 = no measurement, as in sparse
LiDAR ground truth) neither pull valid values towards zero nor get filled far from a measurement.
Intrinsics follow with ``Intrinsics.scaled``.
"""

from __future__ import annotations

import cv2
import numpy as np


def fit_long_side(width: int, height: int, long_side: int | None) -> tuple[int, int]:
    """The size with the longer side at most ``long_side`` pixels and the aspect ratio kept."""
    scale = 1.0 if long_side is None else min(1.0, long_side / max(width, height))
    return max(1, round(width * scale)), max(1, round(height * scale))


def resize_image(array: np.ndarray, width: int, height: int) -> np.ndarray:
    """A dense image (RGB, confidence) at ``width`` x ``height``: area-averaged down, bilinear up."""
    if array.shape[1] == width and array.shape[0] == height:
        return array
    return cv2.resize(array, (width, height), interpolation=_interpolation(array.shape, width, height))


def resize_depth(depth: np.ndarray, width: int, height: int) -> np.ndarray:
    """[H, W] float32 depth at ``width`` x ``height``, averaging only valid (finite, positive) pixels.

    A target pixel is valid where any valid source pixel contributes to it; there its value is the
    weighted mean of those alone. Dense maps resample exactly as with plain bilinear/area.
    """
    valid = np.isfinite(depth) & (depth > 0)
    weights = valid.astype(np.float32)
    values = np.where(valid, depth, 0).astype(np.float32)
    num = resize_image(values, width, height)
    den = resize_image(weights, width, height)
    out = np.zeros((height, width), np.float32)
    np.divide(num, den, out=out, where=den > 1e-6)
    return out


def _interpolation(shape: tuple[int, ...], width: int, height: int) -> int:
    return cv2.INTER_AREA if width * height < shape[0] * shape[1] else cv2.INTER_LINEAR
