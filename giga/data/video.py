"""A video file read with OpenCV, with a pinhole intrinsics YAML (default: the video path with ``.yaml``).

Frames are decoded in order through one open capture: a forward step of a few frames is read
through, and only a jump backwards or far ahead seeks (seeking decodes from the previous keyframe
anyway). Frame ``i`` of the container is the image ``"<file>#<i>"``; timestamps are ``i / fps``, with
the container's frame rate unless ``fps`` is given.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from giga.data.base import SequenceDataset, SequenceIndex, expand
from giga.data.calib import read_intrinsics_yaml
from giga.data.folder import check_fps
from giga.errors import DatasetError

log = logging.getLogger(__name__)


class VideoFile(SequenceDataset):
    """The frames of the video ``root``. Call ``close()`` to release the file."""

    name = "video"

    #: Forward gaps up to this many frames are decoded through rather than seeked.
    max_skip = 64

    def __init__(
        self,
        root: str | Path,  # the video file, any container OpenCV can decode (mandatory)
        intrinsics=None,  # the intrinsics YAML: fx, fy, cx, cy, optionally width, height (null: the video with .yaml)
        fps: float | None = None,  # frame rate for the timestamps, frame i at i / fps (null: the container's own)
        start: int = 0,  # the first raw frame used (0: the sequence's first)
        end: int | None = None,  # the raw frame the selection stops before (exclusive; null: the sequence's end)
        stride: int = 1,  # every this many raw frames from start (1: all)
    ):
        self.path = expand(root, "data.root")
        if not self.path.is_file():
            raise DatasetError(f"data.root={self.path} is not a video file: use the folder dataset for images")
        default = self.path.with_suffix(".yaml")
        self.intrinsics_path = default if intrinsics is None else Path(str(intrinsics)).expanduser()
        self.fps = fps
        self._capture = None
        self._next: int | None = None  # the container frame the capture returns next, None when unknown
        super().__init__(start, end, stride)

    def _open(self):
        import cv2

        capture = cv2.VideoCapture(str(self.path))
        if not capture.isOpened():
            raise DatasetError(f"OpenCV cannot open the video {self.path}: re-encode it (e.g. H.264 in .mp4)")
        self._capture, self._next = capture, 0
        return capture

    def _count_frames(self, capture) -> int:
        """The container's frame count if its last frame is there and nothing follows; else counted by decoding."""
        import cv2

        n = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
        ok = n > 0 and capture.set(cv2.CAP_PROP_POS_FRAMES, n - 1) and capture.grab() and not capture.grab()
        if not ok:
            log.warning("%s: the container says %d frames, which is wrong: counting them", self.path, n)
            capture.set(cv2.CAP_PROP_POS_FRAMES, 0)
            n = 0
            while capture.grab():
                n += 1
        capture.set(cv2.CAP_PROP_POS_FRAMES, 0)
        self._next = 0
        return n

    def _index(self) -> SequenceIndex:
        import cv2

        capture = self._open()
        n = self._count_frames(capture)
        if n == 0:
            raise DatasetError(f"video {self.path} holds no decodable frame")
        fps = check_fps(capture.get(cv2.CAP_PROP_FPS) if self.fps is None else self.fps,
                        "data.fps (or the frame rate of the video)")
        size = (int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)), int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT)))
        intrinsics = read_intrinsics_yaml(self.intrinsics_path, size)
        images = [f"{self.path}#{i}" for i in range(n)]
        return SequenceIndex(images=images, timestamps=np.arange(n) / fps, intrinsics=intrinsics)

    def _load_image(self, raw: int) -> np.ndarray | None:
        import cv2

        capture = self._capture if self._capture is not None else self._open()
        if self._next is None or not 0 <= raw - self._next <= self.max_skip:
            capture.set(cv2.CAP_PROP_POS_FRAMES, raw)
        else:
            for _ in range(raw - self._next):
                capture.grab()
        ok, bgr = capture.read()
        self._next = raw + 1 if ok else None
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB) if ok else None

    def close(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None
