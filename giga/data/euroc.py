"""EuRoC MAV, left camera: ``mav0/cam0/data/*.png`` listed in ``mav0/cam0/data.csv`` (ns, file name).

``mav0/cam0/sensor.yaml`` gives ``intrinsics`` [fu, fv, cu, cv], radial-tangential
``distortion_coefficients`` [k1, k2, p1, p2], ``resolution`` and ``T_BS`` (body_T_cam, 16 numbers).
The images are undistorted on load onto the pinhole camera of ``getOptimalNewCameraMatrix(alpha=0)``
(only valid pixels), whose K is reported. Ground truth ``mav0/state_groundtruth_estimate0/data.csv``
(ns, position, quaternion w x y z, ...) is world_T_body at 200 Hz: it is interpolated to the image
times, frames outside its span are dropped, and each pose is moved onto the camera with ``T_BS``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from giga.data.base import SequenceDataset, SequenceIndex, check_image_sizes, expand, read_image, require_dir
from giga.data.calib import Undistorter, check_calibrated_size, make_intrinsics
from giga.data.tables import line_numbers, read_file_list, read_numbers
from giga.data.trajectory import interpolate_poses, poses_from_quaternions
from giga.errors import DatasetError

RADTAN = ("radial-tangential", "radtan")


def read_sensor_yaml(path: Path) -> dict:
    """The camera entries of a EuRoC ``sensor.yaml`` as arrays, checked."""
    import yaml

    if not path.is_file():
        raise DatasetError(f"camera calibration {path} does not exist: every EuRoC camera folder ships a sensor.yaml")
    try:
        data = yaml.safe_load(path.read_text())
        model = data.get("distortion_model", "radial-tangential")
        out = {
            "intrinsics": np.array(data["intrinsics"], dtype=np.float64).reshape(4),
            "distortion": np.array(data["distortion_coefficients"], dtype=np.float64).reshape(4),
            "resolution": tuple(int(v) for v in data["resolution"]),
            "T_BS": np.array(data["T_BS"]["data"], dtype=np.float64).reshape(4, 4),
        }
    except (yaml.YAMLError, AttributeError, KeyError, TypeError, ValueError) as e:
        raise DatasetError(
            f"camera calibration {path} is malformed ({type(e).__name__}: {e}): it needs intrinsics [fu, fv, cu, cv], "
            "distortion_coefficients [k1, k2, p1, p2], resolution [w, h] and T_BS.data (16 numbers)"
        ) from None
    if model not in RADTAN:
        raise DatasetError(f"camera calibration {path}: distortion_model {model!r} is not supported, only "
                           "radial-tangential")
    if len(out["resolution"]) != 2:
        raise DatasetError(f"camera calibration {path}: resolution must be [width, height]")
    return out


class EurocMav(SequenceDataset):
    """One EuRoC MAV sequence: ``root``, or ``root/sequence`` when a sequence is given."""

    name = "euroc"

    def __init__(
        self,
        root: str | Path,  # a EuRoC sequence folder (holding mav0/), or the folder of several (mandatory)
        sequence=None,  # the sequence's folder under root, e.g. MH_01_easy (null: root is the sequence)
        start: int = 0,  # the first raw frame used (0: the sequence's first)
        end: int | None = None,  # the raw frame the selection stops before (exclusive; null: the sequence's end)
        stride: int = 1,  # every this many raw frames from start (1: all)
    ):
        root = expand(root, "data.root")
        self.folder = root if sequence is None else require_dir(root / str(sequence), "sequence folder")
        super().__init__(start, end, stride)

    def _index(self) -> SequenceIndex:
        import cv2

        cam = require_dir(self.folder / "mav0" / "cam0", "EuRoC camera folder")
        csv = cam / "data.csv"
        if not csv.is_file():
            raise DatasetError(f"image list {csv} does not exist: data.root must be a EuRoC sequence (holding mav0/)")
        stamps_ns, names = read_file_list(csv, sep=",")
        times = stamps_ns * 1e-9
        images = [str(cam / "data" / n) for n in names]

        sensor = read_sensor_yaml(cam / "sensor.yaml")
        size = check_image_sizes(images)
        check_calibrated_size(size, sensor["resolution"], cam / "sensor.yaml")
        fu, fv, cu, cv = sensor["intrinsics"]
        K = np.array([[fu, 0.0, cu], [0.0, fv, cv], [0.0, 0.0, 1.0]])
        new_K, _ = cv2.getOptimalNewCameraMatrix(K, sensor["distortion"], size, alpha=0)
        self._undistort = Undistorter(K, sensor["distortion"], size, new_K)
        intrinsics = make_intrinsics(new_K, size, cam / "sensor.yaml")

        gt = None
        gt_path = self.folder / "mav0" / "state_groundtruth_estimate0" / "data.csv"
        if gt_path.is_file():
            rows = read_numbers(gt_path, 8, "'timestamp, p_x, p_y, p_z, q_w, q_x, q_y, q_z, ...'", sep=",",
                                at_least=True)
            world_T_body = poses_from_quaternions(rows[:, 1:4], rows[:, [5, 6, 7, 4]], gt_path, line_numbers(gt_path))
            poses, inside = interpolate_poses(times, rows[:, 0] * 1e-9, world_T_body, gt_path)
            if not inside.any():
                raise DatasetError(f"no image of {csv} lies within the time span of {gt_path}: wrong ground truth?")
            gt = poses @ sensor["T_BS"]
            times, images = times[inside], [images[i] for i in np.flatnonzero(inside)]
        return SequenceIndex(images=images, timestamps=times, intrinsics=intrinsics, gt_poses=gt)

    def _load_image(self, raw: int) -> np.ndarray | None:
        image = read_image(self.index.images[raw])
        return None if image is None else self._undistort(image)
