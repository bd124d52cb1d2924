"""Hard sequences made from real frames at test time: stops, gaps, dropped frames, exposure jumps.

Each takes a list of ``Frame`` (a real drive with ground truth) and returns a new list with
consecutive indices and timestamps, the ground truth following the images, so that a tracker can
be run on it and scored with the usual ATE. Nothing is written to disk.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from giga.types import Frame

#: KITTI's frame interval (s): the derived timestamps keep the original rate.
FRAME_INTERVAL_S = 0.1


def renumber(frames: list[Frame], interval_s: float = FRAME_INTERVAL_S) -> list[Frame]:
    """The frames with indices 0.. and timestamps at ``interval_s``, in the given order."""
    return [replace(f, index=i, timestamp=i * interval_s) for i, f in enumerate(frames)]


def with_stop(frames: list[Frame], at: int, length: int, noise: float = 2.0, seed: int = 0) -> list[Frame]:
    """A stop of ``length`` frames at frame ``at``: its image repeated with fresh sensor noise (grey levels)."""
    rng = np.random.default_rng(seed)
    held = frames[at]
    stop = [replace(held, image=_noisy(held.image, noise, rng)) for _ in range(length)]
    return renumber(frames[: at + 1] + stop + frames[at + 1:])


def with_blank(frames: list[Frame], at: int, length: int, value: int = 0) -> list[Frame]:
    """``length`` uniform frames (0: black, 255: white) inserted before frame ``at``, posed as frame ``at - 1``."""
    blank = replace(frames[at - 1], image=np.full_like(frames[at - 1].image, value))
    return renumber(frames[:at] + [blank] * length + frames[at:])


def with_dropped(frames: list[Frame], start: int, count: int) -> list[Frame]:
    """Frames ``start .. start + count - 1`` removed: a jump in the motion, as a lost camera packet gives."""
    return renumber(frames[:start] + frames[start + count:])


def with_exposure(frames: list[Frame], start: int, gain: float) -> list[Frame]:
    """Every frame from ``start`` on brightened (or darkened) by ``gain``, clipped: an auto-exposure jump."""
    def scaled(f: Frame) -> Frame:
        return replace(f, image=np.clip(f.image.astype(np.float32) * gain, 0, 255).astype(np.uint8))
    return renumber(frames[:start] + [scaled(f) for f in frames[start:]])


def with_reversal(frames: list[Frame], at: int, length: int) -> list[Frame]:
    """After frame ``at``, ``length`` frames played backwards, then forwards again: the camera backs up."""
    back = frames[at - length:at][::-1]
    return renumber(frames[:at + 1] + back + frames[at - length + 1:])


def _noisy(image: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    return np.clip(image + rng.normal(0.0, sigma, image.shape), 0, 255).astype(np.uint8)
