"""TUM RGB-D: a folder with ``rgb.txt`` and optional ``depth.txt`` and ``groundtruth.txt``.

``rgb.txt`` and ``depth.txt`` list ``timestamp filename`` per line, ``groundtruth.txt``
``timestamp tx ty tz qx qy qz qw`` (world_T_cam); ``#`` starts a comment. The three streams run on
their own clocks, so each rgb frame takes the nearest depth map and pose within ``max_dt``: frames
without a pose are dropped when there is ground truth, frames without depth keep ``None``. Depth PNGs
store 1/5000 m. Intrinsics are the published ones of the freiburg1/2/3 camera named in the folder,
each overridable.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from giga.data.base import SequenceDataset, SequenceIndex, check_image_sizes, expand, require_dir
from giga.data.calib import make_intrinsics
from giga.data.tables import line_numbers, read_file_list, read_numbers
from giga.data.trajectory import nearest, poses_from_quaternions
from giga.errors import DatasetError

TUM_DEPTH_SCALE = 1.0 / 5000.0

#: fx, fy, cx, cy of the three TUM cameras (https://cvg.cit.tum.de/data/datasets/rgbd-dataset/file_formats).
TUM_CAMERAS = {
    "1": (517.3, 516.5, 318.6, 255.3),
    "2": (520.9, 521.0, 325.1, 249.7),
    "3": (535.4, 539.2, 320.1, 247.6),
}


class TumRgbd(SequenceDataset):
    """One TUM RGB-D sequence: ``root``, or ``root/sequence`` when a sequence is given."""

    name = "tum"

    def __init__(
        self,
        root: str | Path,  # a TUM RGB-D sequence folder (holding rgb.txt), or the folder of several (mandatory)
        sequence=None,  # the sequence's folder under root, e.g. rgbd_dataset_freiburg1_xyz (null: root itself)
        # seconds: an rgb frame takes the nearest depth map and pose within this (the streams' clocks differ)
        max_dt: float = 0.02,
        # focal length x (px) in place of the freiburg1/2/3 camera's the folder names (null: that camera's;
        # a folder naming none needs all of fx, fy, cx, cy)
        fx: float | None = None,
        fy: float | None = None,  # focal length y (px), as fx
        cx: float | None = None,  # principal point x (px), as fx
        cy: float | None = None,  # principal point y (px), as fx
        start: int = 0,  # the first raw frame used (0: the sequence's first)
        end: int | None = None,  # the raw frame the selection stops before (exclusive; null: the sequence's end)
        stride: int = 1,  # every this many raw frames from start (1: all)
    ):
        root = expand(root, "data.root")
        self.folder = root if sequence is None else require_dir(root / str(sequence), "sequence folder")
        self.max_dt = float(max_dt)
        self._overrides = (fx, fy, cx, cy)
        super().__init__(start, end, stride)

    def _camera(self) -> tuple[float, ...]:
        """fx, fy, cx, cy: the freiburg preset of the folder name, with the given overrides."""
        found = re.findall(r"freiburg([123])", str(self.folder))
        if not found:
            if None in self._overrides:
                raise DatasetError(
                    f"cannot tell the TUM camera of {self.folder}: its name has no freiburg1/2/3; "
                    "pass data.fx, data.fy, data.cx and data.cy"
                )
            return tuple(float(v) for v in self._overrides)
        return tuple(float(p if o is None else o) for o, p in zip(self._overrides, TUM_CAMERAS[found[-1]], strict=True))

    def _stream(self, name: str) -> tuple[np.ndarray, list[str]]:
        """Timestamps and absolute paths of the files listed in ``rgb.txt`` or ``depth.txt``."""
        times, files = read_file_list(self.folder / name)
        return times, [str(self.folder / f) for f in files]

    def _index(self) -> SequenceIndex:
        if not (self.folder / "rgb.txt").is_file():
            raise DatasetError(f"{self.folder / 'rgb.txt'} does not exist: data.root (and data.sequence) must name "
                               "a TUM RGB-D sequence folder")
        times, images = self._stream("rgb.txt")

        depths = None
        if (self.folder / "depth.txt").is_file():
            depth_times, depth_files = self._stream("depth.txt")
            match = nearest(times, depth_times, self.max_dt)
            depths = [depth_files[j] if j >= 0 else None for j in match]

        gt = None
        gt_path = self.folder / "groundtruth.txt"
        if gt_path.is_file():
            rows = read_numbers(gt_path, 8, "'timestamp tx ty tz qx qy qz qw'")
            match = nearest(times, rows[:, 0], self.max_dt)
            keep = match >= 0
            if not keep.any():
                raise DatasetError(f"no rgb frame of {self.folder} is within data.max_dt={self.max_dt} s of a pose "
                                   f"in {gt_path}: check the file or raise data.max_dt")
            all_gt = poses_from_quaternions(rows[:, 1:4], rows[:, 4:8], gt_path, line_numbers(gt_path))
            gt = all_gt[match[keep]]
            times, images = times[keep], [images[i] for i in np.flatnonzero(keep)]
            depths = None if depths is None else [depths[i] for i in np.flatnonzero(keep)]

        fx, fy, cx, cy = self._camera()
        K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
        intrinsics = make_intrinsics(K, check_image_sizes(images), self.folder)
        return SequenceIndex(images=images, timestamps=times, intrinsics=intrinsics, gt_poses=gt, depths=depths,
                             depth_scale=TUM_DEPTH_SCALE)
