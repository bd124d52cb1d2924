"""``keyframe_images/``: the image of each keyframe whose frame came from no file, for ``giga-export``.

A COLMAP model or a nerfstudio dataset needs the images its cameras saw. Frames read from image files
are found again through ``frames.jsonl``'s ``source``; frames that were made (the synthetic streets)
or decoded (a video) have no file behind them, so the run writes their keyframes here as it goes, as
PNG: exactly the pixels that were tracked and mapped.
"""

from __future__ import annotations

from pathlib import Path

import cv2

from giga.atomic import replacing
from giga.callbacks.base import Callback

KEYFRAME_IMAGES = "keyframe_images"


def keyframe_image_path(run_dir: str | Path, index: int) -> Path:
    """Where the run keeps the image of frame ``index`` when no file holds it."""
    return Path(run_dir) / KEYFRAME_IMAGES / f"{index:06d}.png"


class KeyframeImageCallback(Callback):
    def __init__(self, run_dir: str | Path):
        self.run_dir = Path(run_dir)

    def on_keyframe(self, result, keyframe) -> None:
        frame = keyframe.frame
        if frame.source and Path(frame.source).is_file():
            return
        path = keyframe_image_path(self.run_dir, frame.index)
        path.parent.mkdir(parents=True, exist_ok=True)
        ok, data = cv2.imencode(".png", cv2.cvtColor(frame.image, cv2.COLOR_RGB2BGR))
        if not ok:
            raise OSError(f"OpenCV could not encode the image of frame {frame.index}")
        with replacing(path) as tmp:
            tmp.write_bytes(data.tobytes())
