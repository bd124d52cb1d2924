"""What every dataset loader shares: frame selection, image reading, bad-input handling.

A loader subclass validates its folder in ``__init__`` (so a bad path fails before any model is
loaded) and fills a ``SequenceIndex``; this base turns it into ``Frame`` objects one at a time.
An image that cannot be decoded mid-sequence is skipped with a warning and counted in
``skipped_frames``; everything else wrong with the input raises ``DatasetError`` naming the file.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from giga.checkpoint import Stateful
from giga.errors import DatasetError
from giga.types import Frame, Intrinsics

log = logging.getLogger(__name__)

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm", ".pgm")


@dataclass
class SequenceIndex:
    """Everything a loader found, before frame selection. Lists are aligned per raw frame."""

    images: Sequence[str]  # image file per frame (or "video#i" for containers)
    timestamps: np.ndarray  # [N] seconds
    intrinsics: Intrinsics
    gt_poses: np.ndarray | None = None  # [N, 4, 4] world_T_cam
    depths: Sequence[str | None] | None = None  # depth file per frame, when the dataset has depth
    depth_scale: float = 1.0  # metres per stored depth unit (KITTI/TUM 16-bit PNGs)


def list_images(folder: Path) -> list[Path]:
    """Image files of ``folder`` in name order; a clear error when there are none."""
    if not folder.is_dir():
        raise DatasetError(f"image folder {folder} does not exist: check data.root and data.sequence")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise DatasetError(f"image folder {folder} holds no images ({', '.join(IMAGE_SUFFIXES)})")
    return files


def require_dir(path: Path, what: str) -> Path:
    if not path.is_dir():
        raise DatasetError(f"{what} {path} does not exist: check data.root and data.sequence")
    return path


def check_same_length(what: str, path: Path | str, n: int, n_images: int) -> None:
    if n != n_images:
        raise DatasetError(f"{what} {path} has {n} entries but the sequence has {n_images} images: they must match")


def check_image_sizes(images: Sequence[str], expected: tuple[int, int] | None = None) -> tuple[int, int]:
    """Read only the headers and demand one size; returns (width, height).

    Files whose header cannot be read are left for the frame loop to skip as corrupt.
    """
    from PIL import Image

    size = expected
    for path in images:
        try:
            with Image.open(path) as im:
                s = im.size
        except Exception:
            continue
        if size is None:
            size = s
        elif s != size:
            raise DatasetError(
                f"image {path} is {s[0]}x{s[1]} but the sequence is {size[0]}x{size[1]}: "
                "all images of a sequence must have one size"
            )
    if size is None:
        raise DatasetError(f"no readable image among {len(images)} files starting at {images[0] if images else '?'}")
    return size


def read_image(path: str) -> np.ndarray | None:
    """[H, W, 3] uint8 RGB, or None when the file cannot be decoded."""
    import cv2

    image = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if image is None or image.size == 0:
        return None
    if image.dtype != np.uint8:  # 16-bit colour: keep the top byte
        image = (image / 257).astype(np.uint8) if image.dtype == np.uint16 else image.astype(np.uint8)
    if image.ndim == 2:
        return cv2.cvtColor(image, cv2.COLOR_GRAY2RGB)
    if image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2RGB)
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def read_depth(path: str, scale: float) -> np.ndarray | None:
    """[H, W] float32 metres from a 16-bit PNG (or .npy), 0 where unknown."""
    if path.endswith(".npy"):
        depth = np.load(path).astype(np.float32)
    else:
        import cv2

        raw = cv2.imread(path, cv2.IMREAD_ANYDEPTH)
        if raw is None:
            return None
        depth = raw.astype(np.float32) * scale
    depth[~np.isfinite(depth)] = 0.0
    return depth


class SequenceDataset(Stateful):
    """A sequence of frames selected by ``start``, ``end`` (exclusive) and ``stride``.

    Subclasses implement ``_index()`` and may override ``_load_image`` (synthetic or video data).
    """

    #: Short name used in logs and metrics.
    name = "sequence"
    STATE = ("skipped_frames",)

    def __init__(
        self,
        start: int = 0,  # the first raw frame used (0: the sequence's first)
        end: int | None = None,  # the raw frame the selection stops before (exclusive; null: the sequence's end)
        stride: int = 1,  # every this many raw frames from start (1: all)
    ):
        if stride < 1:
            raise DatasetError(f"data.stride must be >= 1, got {stride}")
        if start < 0:
            raise DatasetError(f"data.start must be >= 0, got {start}")
        self.index = self._index()
        n = len(self.index.images)
        if end is not None and end <= start:
            raise DatasetError(f"data.end ({end}) must be greater than data.start ({start})")
        if start >= n:
            raise DatasetError(f"data.start ({start}) is past the end of the sequence ({n} frames)")
        self._selection = np.arange(start, min(n, end) if end is not None else n, stride)
        self.skipped_frames: list[str] = []  # saved in a run's checkpoints: a resumed run reads on from its place

    def _index(self) -> SequenceIndex:
        raise NotImplementedError

    def _load_image(self, raw: int) -> np.ndarray | None:
        return read_image(self.index.images[raw])

    def _load_depth(self, raw: int) -> np.ndarray | None:
        depths = self.index.depths
        if depths is None or depths[raw] is None:
            return None
        return read_depth(depths[raw], self.index.depth_scale)

    def __len__(self) -> int:
        return len(self._selection)

    @property
    def intrinsics(self) -> Intrinsics:
        return self.index.intrinsics

    @property
    def has_gt_poses(self) -> bool:
        return self.index.gt_poses is not None

    @property
    def has_gt_depth(self) -> bool:
        return self.index.depths is not None

    @property
    def gt_poses(self) -> np.ndarray | None:
        """[N, 4, 4] ground truth of the selected frames, or None."""
        return None if self.index.gt_poses is None else self.index.gt_poses[self._selection]

    @property
    def timestamps(self) -> np.ndarray:
        return np.asarray(self.index.timestamps, dtype=np.float64)[self._selection]

    def frame(self, i: int) -> Frame | None:
        """The ``i``-th selected frame, or None (and a warning) when its image is unreadable."""
        raw = int(self._selection[i])
        image = self._load_image(raw)
        if image is None:
            source = self.index.images[raw]
            log.warning("skipping frame %d: cannot decode %s", i, source)
            self.skipped_frames.append(str(source))
            return None
        gt = None if self.index.gt_poses is None else self.index.gt_poses[raw]
        return Frame(
            index=i,
            timestamp=float(self.index.timestamps[raw]),
            image=image,
            intrinsics=self.index.intrinsics,
            gt_pose=gt,
            gt_depth=self._load_depth(raw),
            source=str(self.index.images[raw]),
        )

    def __iter__(self) -> Iterator[Frame]:
        return self.frames()

    def frames(self, start: int = 0) -> Iterator[Frame]:
        """The readable frames from the ``start``-th on (a resumed run's)."""
        for i in range(start, len(self)):
            frame = self.frame(i)
            if frame is not None:
                yield frame

    def describe(self) -> dict:
        return {"name": self.name, "frames": len(self), "has_gt_poses": self.has_gt_poses,
                "has_gt_depth": self.has_gt_depth, "width": self.intrinsics.width,
                "height": self.intrinsics.height}


def expand(path: str | os.PathLike | None, key: str) -> Path:
    """A dataset root from the config: required, user-expanded, must exist."""
    if path is None or str(path) in ("", "???"):
        raise DatasetError(f"{key} is not set: pass {key}=/path/to/dataset on the command line")
    p = Path(os.path.expanduser(str(path))).resolve()
    if not p.exists():
        raise DatasetError(f"{key}={path} does not exist: pass the folder that holds the dataset")
    return p
