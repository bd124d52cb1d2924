"""Camera calibration shared by the loaders: checked intrinsics, intrinsics YAML files, undistortion maps."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from giga.errors import DatasetError
from giga.types import Intrinsics

INTRINSICS_YAML_KEYS = "fx, fy, cx, cy (pixels), optionally width, height"


def make_intrinsics(K: np.ndarray, size: tuple[int, int], source: Path | str) -> Intrinsics:
    """Intrinsics of the 3x3 ``K`` for images of ``size`` (width, height); bad values name ``source``."""
    try:
        return Intrinsics.from_K(K, *size)
    except ValueError as e:
        raise DatasetError(f"calibration {source} is unusable: {e}") from None


def check_calibrated_size(size: tuple[int, int], declared: tuple, source: Path) -> None:
    """Demand that the images (``size``) are the ones the calibration ``source`` was made for."""
    if tuple(declared) != tuple(size):
        raise DatasetError(
            f"calibration {source} is for {declared[0]}x{declared[1]} images but the images are "
            f"{size[0]}x{size[1]}: use the calibration of this camera and resolution"
        )


def read_intrinsics_yaml(path: Path, size: tuple[int, int]) -> Intrinsics:
    """Pinhole intrinsics from a YAML file with ``INTRINSICS_YAML_KEYS``, for images of ``size``."""
    import yaml

    hint = f"it must be a YAML mapping with keys {INTRINSICS_YAML_KEYS}"
    if not path.is_file():
        raise DatasetError(f"intrinsics file {path} does not exist: write one ({hint}) or set data.intrinsics")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise DatasetError(f"intrinsics file {path} is not valid YAML ({e}): {hint}") from None
    if not isinstance(data, dict):
        raise DatasetError(f"intrinsics file {path}: {hint}")
    try:
        fx, fy, cx, cy = (float(data[k]) for k in ("fx", "fy", "cx", "cy"))
    except KeyError as e:
        raise DatasetError(f"intrinsics file {path} has no key {e}: {hint}") from None
    except (TypeError, ValueError):
        raise DatasetError(f"intrinsics file {path} holds a non-number for fx, fy, cx or cy: {hint}") from None
    check_calibrated_size(size, (data.get("width", size[0]), data.get("height", size[1])), path)
    return make_intrinsics(np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]), size, path)


class Undistorter:
    """Remaps distorted images onto the pinhole camera ``new_K``, with maps computed once.

    ``dist`` is OpenCV's radial-tangential (k1, k2, p1, p2[, k3]) or, with ``fisheye``, its
    equidistant (k1, k2, k3, k4) model.
    """

    def __init__(self, K: np.ndarray, dist: np.ndarray, size: tuple[int, int], new_K: np.ndarray,
                 fisheye: bool = False):
        import cv2

        K, dist, new_K = (np.asarray(a, dtype=np.float64) for a in (K, dist, new_K))
        if fisheye:
            init = cv2.fisheye.initUndistortRectifyMap
            self._maps = init(K, dist.reshape(-1)[:4], np.eye(3), new_K, size, cv2.CV_16SC2)
        else:
            self._maps = cv2.initUndistortRectifyMap(K, dist.reshape(-1), None, new_K, size, cv2.CV_16SC2)

    def __call__(self, image: np.ndarray) -> np.ndarray:
        import cv2

        return cv2.remap(image, *self._maps, interpolation=cv2.INTER_LINEAR)
