"""Any folder of images, in name order, with a pinhole intrinsics YAML (``fx, fy, cx, cy``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from giga.data.base import SequenceDataset, SequenceIndex, check_image_sizes, expand, list_images
from giga.data.calib import read_intrinsics_yaml
from giga.errors import DatasetError


def check_fps(fps, key: str = "data.fps") -> float:
    fps = float(fps)
    if not np.isfinite(fps) or fps <= 0:
        raise DatasetError(f"{key} must be a positive frame rate, got {fps}")
    return fps


class ImageFolder(SequenceDataset):
    """The images of ``root``, ``fps`` apart; intrinsics from ``intrinsics`` (default ``root/intrinsics.yaml``)."""

    name = "folder"

    def __init__(
        self,
        root: str | Path,  # the folder of images, read in name order (mandatory)
        intrinsics=None,  # the intrinsics YAML: fx, fy, cx, cy, optionally width, height (null: root/intrinsics.yaml)
        fps: float = 10.0,  # the images' frame rate: frame i is at i / fps seconds
        start: int = 0,  # the first raw frame used (0: the sequence's first)
        end: int | None = None,  # the raw frame the selection stops before (exclusive; null: the sequence's end)
        stride: int = 1,  # every this many raw frames from start (1: all)
    ):
        self.root = expand(root, "data.root")
        default = self.root / "intrinsics.yaml"
        self.intrinsics_path = default if intrinsics is None else Path(str(intrinsics)).expanduser()
        self.fps = check_fps(fps)
        super().__init__(start, end, stride)

    def _index(self) -> SequenceIndex:
        images = [str(p) for p in list_images(self.root)]
        intrinsics = read_intrinsics_yaml(self.intrinsics_path, check_image_sizes(images))
        return SequenceIndex(images=images, timestamps=np.arange(len(images)) / self.fps, intrinsics=intrinsics)
