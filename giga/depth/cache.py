"""Depth predictions in the on-disk frame cache (``depth.cache=~/.cache/giga/depth``, ``giga.frame_cache``).

Depth is kept as float32: float16 would halve the files, but its steps are 6 cm at 80 m (3 cm
rounding), coarse for outdoor metric depth.
"""

from __future__ import annotations

import os

import numpy as np

from giga.frame_cache import FrameCache
from giga.types import DepthPrediction, Intrinsics


class DepthCache(FrameCache[DepthPrediction]):
    """Depth predictions stored as ``<root>/<key[:2]>/<key>.npz``."""

    def __init__(self, root: str | os.PathLike):
        super().__init__(root, "depth", encode_depth, decode_depth)


def encode_depth(pred: DepthPrediction) -> dict[str, np.ndarray]:
    arrays = {"depth": np.asarray(pred.depth, np.float32), "is_metric": np.asarray(pred.is_metric),
              "source": np.asarray(pred.source)}
    if pred.confidence is not None:
        arrays["confidence"] = np.asarray(pred.confidence, np.float32)
    if pred.intrinsics is not None:
        k = pred.intrinsics
        arrays["intrinsics"] = np.array([k.fx, k.fy, k.cx, k.cy, k.width, k.height], np.float64)
    return arrays


def decode_depth(data) -> DepthPrediction:
    depth = data["depth"]
    if depth.ndim != 2 or depth.dtype != np.float32:
        raise ValueError(f"depth entry is {depth.dtype} {depth.shape}, not a float32 [H, W] map")
    intrinsics = None
    if "intrinsics" in data:
        fx, fy, cx, cy, w, h = data["intrinsics"].tolist()
        intrinsics = Intrinsics(fx, fy, cx, cy, int(w), int(h))
    confidence = data["confidence"] if "confidence" in data else None
    return DepthPrediction(depth=depth, is_metric=bool(data["is_metric"]), confidence=confidence,
                           intrinsics=intrinsics, source=str(data["source"]))
