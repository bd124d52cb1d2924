"""KITTI-360 perspective cameras: ``root/data_2d_raw/<seq>/image_0{camera}/data_rect/*.png``.

Also read: ``root/calibration/perspective.txt`` (``P_rect_0{camera}: 12 numbers``),
``root/data_2d_raw/<seq>/image_0{camera}/timestamps.txt`` (one ISO date per frame; else 10 Hz) and
``root/data_poses/<seq>/cam0_to_world.txt`` (``frame 16 numbers`` per line: rectified camera 0 to
world). The poses skip frames (the car standing still, the start of a drive), so when the file
exists the sequence is cut down to the frames that have a pose: the others have no ground truth.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from giga.data.base import SequenceDataset, SequenceIndex, check_image_sizes, check_same_length, expand, list_images
from giga.data.calib import make_intrinsics
from giga.data.kitti import KITTI_FPS, rectified_offset
from giga.data.tables import calib_matrix, line_numbers, read_calib_rows, read_numbers, read_rows
from giga.data.trajectory import check_poses
from giga.errors import DatasetError

log = logging.getLogger(__name__)


def drive_name(sequence) -> str:
    """``2013_05_28_drive_000N_sync`` from a drive number, or the full name as given."""
    if isinstance(sequence, int) or str(sequence).isdigit():
        return f"2013_05_28_drive_{int(sequence):04d}_sync"
    return str(sequence)


def parse_iso_times(lines: list[str], path) -> np.ndarray:
    """Seconds since the epoch of ``YYYY-MM-DD hh:mm:ss.fffffffff`` strings."""
    try:
        stamps = np.array([s.replace(" ", "T") for s in lines], dtype="datetime64[ns]")
    except ValueError as e:
        raise DatasetError(f"timestamps {path}: {e}: each line must be like 2013-05-28 08:46:02.802588272") from None
    return (stamps - np.datetime64(0, "ns")).astype(np.int64) * 1e-9


class Kitti360(SequenceDataset):
    """One KITTI-360 drive seen by perspective camera 0 (left) or 1 (right)."""

    name = "kitti360"

    def __init__(
        self,
        root: str | Path,  # the KITTI-360 folder: data_2d_raw/, calibration/, optionally data_poses/ (mandatory)
        sequence="2013_05_28_drive_0000_sync",  # the drive: its folder name, or its number (3: ..._drive_0003_sync)
        camera: int = 0,  # the perspective camera: 0 (left) or 1 (right)
        start: int = 0,  # the first raw frame used (0: the sequence's first)
        end: int | None = None,  # the raw frame the selection stops before (exclusive; null: the sequence's end)
        stride: int = 1,  # every this many raw frames from start (1: all)
    ):
        self.root = expand(root, "data.root")
        self.sequence = drive_name(sequence)
        if camera not in (0, 1):
            raise DatasetError(f"data.camera={camera!r}: the KITTI-360 perspective cameras are 0 and 1")
        self.camera = int(camera)
        super().__init__(start, end, stride)

    def _index(self) -> SequenceIndex:
        calib_path = self.root / "calibration" / "perspective.txt"
        if not calib_path.is_file():
            raise DatasetError(f"calibration {calib_path} does not exist: unpack calibration.zip into data.root")
        calib = read_calib_rows(calib_path)
        P = calib_matrix(calib, f"P_rect_0{self.camera}", (3, 4), calib_path)

        cam_dir = self.root / "data_2d_raw" / self.sequence / f"image_0{self.camera}"
        image_dir = cam_dir / "data_rect"
        files = list_images(image_dir)
        try:
            frame_ids = np.array([int(p.stem) for p in files])
        except ValueError:
            raise DatasetError(f"{image_dir} holds images not named by frame number (0000000000.png)") from None
        images = [str(p) for p in files]
        intrinsics = make_intrinsics(P[:, :3], check_image_sizes(images), calib_path)

        times_path = cam_dir / "timestamps.txt"
        if times_path.is_file():
            lines = [" ".join(r) for r in read_rows(times_path, 2, "a date and a time per line")]
            timestamps = parse_iso_times(lines, times_path)
            check_same_length("timestamps", times_path, len(timestamps), len(images))
        else:
            timestamps = frame_ids / KITTI_FPS

        gt = None
        poses_path = self.root / "data_poses" / self.sequence / "cam0_to_world.txt"
        if poses_path.is_file():
            rows = read_numbers(poses_path, 17, "a frame number and 16 numbers (a row-major 4x4)")
            poses = check_poses(rows[:, 1:].reshape(-1, 4, 4), poses_path, line_numbers(poses_path))
            by_frame = dict(zip(rows[:, 0].astype(int), poses, strict=True))
            keep = np.array([f in by_frame for f in frame_ids])
            if keep.any():
                log.info("%s: %d of %d frames have a pose in %s: keeping only those", self.sequence,
                         keep.sum(), len(images), poses_path)
                images = [images[i] for i in np.flatnonzero(keep)]
                timestamps = timestamps[keep]
                gt = np.stack([by_frame[f] for f in frame_ids[keep]])
                if self.camera != 0:
                    gt = gt @ rectified_offset(calib_matrix(calib, "P_rect_00", (3, 4), calib_path), P)
            else:
                log.warning("%s: no frame of %s has a pose in %s: running without ground truth",
                            self.sequence, cam_dir, poses_path)
        return SequenceIndex(images=images, timestamps=timestamps, intrinsics=intrinsics, gt_poses=gt)
