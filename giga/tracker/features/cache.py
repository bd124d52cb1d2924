"""Learned features in the on-disk frame cache (``tracker.features.cache=DIR``, ``giga.frame_cache``).

Keypoints, scores and descriptors are stored as float32, exactly as the network gave them, so a
run from the cache matches and tracks as the run that filled it.
"""

from __future__ import annotations

import os

import numpy as np
import torch

from giga.frame_cache import FrameCache
from giga.tracker.features.base import Features


class FeatureCache(FrameCache[Features]):
    """Features stored as ``<root>/<key[:2]>/<key>.npz``; torch descriptors come back on ``device``."""

    def __init__(self, root: str | os.PathLike, device: torch.device):
        super().__init__(root, "features", _encode, lambda data: _decode(data, device))


def _encode(f: Features) -> dict[str, np.ndarray]:
    descriptors = f.descriptors
    arrays = {"keypoints": np.asarray(f.keypoints, np.float32), "image_size": np.asarray(f.image_size, np.int64),
              "torch": np.asarray(isinstance(descriptors, torch.Tensor))}
    arrays["descriptors"] = descriptors.detach().cpu().numpy() if isinstance(descriptors, torch.Tensor) \
        else np.asarray(descriptors)
    if f.scores is not None:
        arrays["scores"] = np.asarray(f.scores, np.float32)
    return arrays


def _decode(data, device: torch.device) -> Features:
    keypoints, descriptors = data["keypoints"], data["descriptors"]
    if keypoints.ndim != 2 or keypoints.shape[1] != 2 or len(descriptors) != len(keypoints):
        raise ValueError(f"features entry holds {keypoints.shape} keypoints and {descriptors.shape} descriptors")
    if bool(data["torch"]):
        descriptors = torch.from_numpy(descriptors).to(device)
    width, height = data["image_size"].tolist()
    return Features(keypoints, descriptors, (int(width), int(height)), data["scores"] if "scores" in data else None)
