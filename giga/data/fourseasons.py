"""4Seasons (https://www.4seasons-dataset.com/documentation), left camera of one recording.

Reads, in the recording folder (``root``, or ``root/sequence``):

- ``undistorted_images/cam0/<ns>.png``: the rectified left images, named by their time in ns
  (the ``frame_id`` of ``times.txt``), which gives the timestamps;
- ``GNSSPoses.txt``: the reference, globally optimised cam0-to-world poses of the keyframes, lines
  ``frame_id, tx, ty, tz, qx, qy, qz, qw, scale, fusion_quality, v3`` after a ``#`` header; or, when
  it is absent, ``result.txt``: the (unoptimised) visual-inertial odometry for every frame,
  ``seconds tx ty tz qx qy qz qw``. Either is interpolated to the image times, and frames outside
  its span are dropped.

The calibration ships separately: ``calibration/undistorted_calib_0.txt`` (or ``Calibration/``), in
the recording folder or the folder above it, in the DSO format whose first line is
``Pinhole fx fy cx cy 0`` and whose last line is the ``width height`` of the undistorted images.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from giga.data.base import SequenceDataset, SequenceIndex, check_image_sizes, expand, list_images, require_dir
from giga.data.calib import check_calibrated_size, make_intrinsics
from giga.data.tables import line_numbers, read_numbers
from giga.data.trajectory import interpolate_poses, poses_from_quaternions
from giga.errors import DatasetError

CALIB_NAME = "undistorted_calib_0.txt"


def read_dso_calib(path: Path) -> tuple[np.ndarray, tuple[int, int]]:
    """(K, (width, height)) of a DSO-style pinhole calibration file."""
    lines = [line.split() for line in path.read_text(errors="replace").splitlines() if line.strip()]
    layout = "a first line 'Pinhole fx fy cx cy 0' and a last line 'width height'"
    if len(lines) < 2:
        raise DatasetError(f"calibration {path} is malformed: expected {layout}")
    try:
        first = lines[0][1:] if lines[0][0].isalpha() else lines[0]
        fx, fy, cx, cy = (float(v) for v in first[:4])
        width, height = (int(v) for v in lines[-1])
    except (IndexError, ValueError):
        raise DatasetError(f"calibration {path} is malformed: expected {layout}") from None
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]), (width, height)


def read_poses(folder: Path) -> tuple[np.ndarray, np.ndarray, Path] | None:
    """(times [N] s, cam0-to-world poses [N, 4, 4], file) of ``GNSSPoses.txt`` or ``result.txt``, if any."""
    gnss = folder / "GNSSPoses.txt"
    if gnss.is_file():
        rows = read_numbers(gnss, 8, "'frame_id, tx, ty, tz, qx, qy, qz, qw, scale, ...'", sep=",", at_least=True)
        times, path = rows[:, 0] * 1e-9, gnss
    elif (folder / "result.txt").is_file():
        path = folder / "result.txt"
        rows = read_numbers(path, 8, "'seconds tx ty tz qx qy qz qw'")
        times = rows[:, 0]
    else:
        return None
    return times, poses_from_quaternions(rows[:, 1:4], rows[:, 4:8], path, line_numbers(path)), path


class FourSeasons(SequenceDataset):
    """One 4Seasons recording: ``root``, or ``root/sequence`` when a sequence is given."""

    name = "fourseasons"

    def __init__(
        self,
        root: str | Path,  # a 4Seasons recording (holding undistorted_images/), or the folder of several (mandatory)
        sequence=None,  # the recording's folder under root (null: root is the recording)
        start: int = 0,  # the first raw frame used (0: the sequence's first)
        end: int | None = None,  # the raw frame the selection stops before (exclusive; null: the sequence's end)
        stride: int = 1,  # every this many raw frames from start (1: all)
    ):
        self.root = expand(root, "data.root")
        self.folder = self.root if sequence is None else require_dir(self.root / str(sequence), "sequence folder")
        super().__init__(start, end, stride)

    def _calib_path(self) -> Path:
        candidates = [base / sub / CALIB_NAME for base in (self.folder, self.folder.parent)
                      for sub in ("calibration", "Calibration")]
        for path in candidates:
            if path.is_file():
                return path
        raise DatasetError(f"calibration {candidates[0]} does not exist: unpack the 4Seasons calibration.zip into "
                           f"{self.folder} or beside it")

    def _index(self) -> SequenceIndex:
        image_dir = self.folder / "undistorted_images" / "cam0"
        files = list_images(image_dir)
        try:
            times = np.array([int(p.stem) for p in files]) * 1e-9
        except ValueError:
            raise DatasetError(f"{image_dir} holds images not named by their time in ns (e.g. "
                               "1585067803391417600.png)") from None
        images = [str(p) for p in files]

        calib_path = self._calib_path()
        K, size = read_dso_calib(calib_path)
        check_calibrated_size(check_image_sizes(images), size, calib_path)
        intrinsics = make_intrinsics(K, size, calib_path)

        gt = None
        poses = read_poses(self.folder)
        if poses is not None:
            ref_times, ref_poses, poses_path = poses
            gt, inside = interpolate_poses(times, ref_times, ref_poses, poses_path)
            if not inside.any():
                raise DatasetError(f"no image of {image_dir} lies within the time span of {poses_path}")
            times, images = times[inside], [images[i] for i in np.flatnonzero(inside)]
        return SequenceIndex(images=images, timestamps=times, intrinsics=intrinsics, gt_poses=gt)
