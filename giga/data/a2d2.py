"""A2D2 front-centre camera: ``root[/sequence]/camera/cam_front_center/*.png``, no ground truth.

Each image has a JSON of the same name beside it whose ``cam_tstamp`` is its time in microseconds.
``root/cams_lidars.json`` describes the camera under ``cameras.front_center``: ``CamMatrix`` (the
undistorted K, which is reported) and ``Resolution`` [width, height]. The dataset's images are the
raw, distorted ones, so when ``CamMatrixOriginal`` and ``Distortion`` are there too they are
undistorted on load onto ``CamMatrix`` as the A2D2 tutorial does (``Lens`` Fisheye or Telecam).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from giga.data.base import (
    SequenceDataset,
    SequenceIndex,
    check_image_sizes,
    expand,
    list_images,
    read_image,
    require_dir,
)
from giga.data.calib import Undistorter, check_calibrated_size, make_intrinsics
from giga.errors import DatasetError

CAMERA = "front_center"


def read_json(path: Path, what: str) -> dict:
    if not path.is_file():
        raise DatasetError(f"{what} {path} does not exist")
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise DatasetError(f"{what} {path} is not valid JSON: {e}") from None


def image_time(image: Path) -> float:
    """Seconds of the ``cam_tstamp`` (microseconds) in the JSON beside an image."""
    path = image.with_suffix(".json")
    try:
        return float(read_json(path, "image metadata")["cam_tstamp"]) * 1e-6
    except (KeyError, TypeError, ValueError):
        raise DatasetError(f"image metadata {path} has no numeric cam_tstamp (microseconds)") from None


class A2D2(SequenceDataset):
    """One A2D2 drive seen by the front-centre camera."""

    name = "a2d2"

    def __init__(
        self,
        root: str | Path,  # the A2D2 camera-lidar folder, holding cams_lidars.json (mandatory)
        sequence=None,  # the drive's folder under root, holding camera/cam_front_center/ (null: root itself)
        start: int = 0,  # the first raw frame used (0: the sequence's first)
        end: int | None = None,  # the raw frame the selection stops before (exclusive; null: the sequence's end)
        stride: int = 1,  # every this many raw frames from start (1: all)
    ):
        self.root = expand(root, "data.root")
        self.folder = self.root if sequence is None else require_dir(self.root / str(sequence), "sequence folder")
        self._undistort: Undistorter | None = None
        super().__init__(start, end, stride)

    def _index(self) -> SequenceIndex:
        files = list_images(self.folder / "camera" / f"cam_{CAMERA}")
        images = [str(p) for p in files]
        times = np.array([image_time(p) for p in files])

        config_path = self.root / "cams_lidars.json"
        try:
            camera = read_json(config_path, "sensor configuration")["cameras"][CAMERA]
            K = np.array(camera["CamMatrix"], dtype=np.float64).reshape(3, 3)
            width, height = (int(v) for v in camera["Resolution"])
            size = (width, height)
            if "CamMatrixOriginal" in camera and "Distortion" in camera:
                self._undistort = Undistorter(np.array(camera["CamMatrixOriginal"]).reshape(3, 3),
                                              np.array(camera["Distortion"]), size, K,
                                              fisheye=camera.get("Lens") == "Fisheye")
        except (KeyError, TypeError, ValueError) as e:
            raise DatasetError(
                f"sensor configuration {config_path} is malformed ({type(e).__name__}: {e}): it needs "
                f"cameras.{CAMERA}.CamMatrix (3x3) and Resolution [width, height]"
            ) from None
        check_calibrated_size(check_image_sizes(images), size, config_path)
        intrinsics = make_intrinsics(K, size, config_path)
        return SequenceIndex(images=images, timestamps=times, intrinsics=intrinsics)

    def _load_image(self, raw: int) -> np.ndarray | None:
        image = read_image(self.index.images[raw])
        return image if image is None or self._undistort is None else self._undistort(image)
