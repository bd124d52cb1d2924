"""Image pairs for the LPIPS agreement test, made identically wherever they are made (numpy and Pillow's PNG
reader only: the reference values were recorded in another environment, with jax instead of torch).

Each pair is two [H, W, 3] float32 images in [0, 1]: a KITTI 06 frame (grey, as three channels,
2x2-averaged to 620 x 188) against the next frame, a frame ten on, itself blurred, itself with noise,
and itself.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

FRAMES = "kitti_odometry/sequences/06/image_0/{:06d}.png"


def frame(data: Path, index: int) -> np.ndarray:
    grey = np.asarray(Image.open(data / FRAMES.format(index)), dtype=np.float64) / 255.0
    h, w = grey.shape[0] // 2 * 2, grey.shape[1] // 2 * 2
    half = grey[:h, :w].reshape(h // 2, 2, w // 2, 2).mean(axis=(1, 3))
    return np.repeat(half[..., None], 3, axis=2).astype(np.float32)


def box_blur(image: np.ndarray, radius: int = 2) -> np.ndarray:
    padded = np.pad(image, ((radius, radius), (radius, radius), (0, 0)), mode="edge").astype(np.float64)
    k = 2 * radius + 1
    c = padded.cumsum(0).cumsum(1)
    c = np.pad(c, ((1, 0), (1, 0), (0, 0)))
    out = c[k:, k:] - c[:-k, k:] - c[k:, :-k] + c[:-k, :-k]
    return (out / (k * k)).astype(np.float32)


def pairs(data: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    a = frame(data, 0)
    noisy = np.clip(a + np.random.default_rng(0).normal(0.0, 0.05, a.shape), 0.0, 1.0).astype(np.float32)
    return {
        "next_frame": (a, frame(data, 1)),
        "ten_frames_on": (a, frame(data, 10)),
        "blurred": (a, box_blur(a)),
        "noisy": (a, noisy),
        "identical": (a, a.copy()),
    }
