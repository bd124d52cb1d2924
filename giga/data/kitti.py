"""KITTI odometry: ``root/sequences/NN/image_{camera}/*.png``, ``calib.txt``, optional ``times.txt``
and ``root/poses/NN.txt``.

``calib.txt`` holds the rectified projections ``P0:`` .. ``P3:`` (12 numbers each); only the rows in use
are required. The poses are world_T_cam of the left grey camera 0 (3x4 per line); for another camera
they are moved onto it with the stereo offset read off its projection matrix. Without ``times.txt``
the frames are 10 Hz apart. ``camera: auto`` takes the left colour camera 2, which the paper renders,
where the sequence has ``image_2``, and otherwise the grey camera 0, saying so.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from giga.data.base import (
    IMAGE_SUFFIXES,
    SequenceDataset,
    SequenceIndex,
    check_image_sizes,
    check_same_length,
    expand,
    list_images,
)
from giga.data.calib import make_intrinsics
from giga.data.tables import calib_matrix, line_numbers, read_calib_rows, read_numbers
from giga.data.trajectory import check_poses
from giga.errors import DatasetError

KITTI_FPS = 10.0
log = logging.getLogger("giga")


def rectified_offset(P_ref: np.ndarray, P_cam: np.ndarray) -> np.ndarray:
    """ref_T_cam of a camera rectified with the reference one, from their 3x4 projections.

    Rectified cameras share one orientation, ``P = K [I | t]`` with ``x_cam = x_rect + t``, so the
    offset is the pure translation ``t_ref - t_cam``.
    """
    T = np.eye(4)
    T[:3, 3] = np.linalg.solve(P_ref[:, :3], P_ref[:, 3]) - np.linalg.solve(P_cam[:, :3], P_cam[:, 3])
    return T


def read_kitti_poses(path: Path) -> np.ndarray:
    """[N, 4, 4] from a KITTI pose file: 12 numbers (a row-major 3x4) per line, each pose checked
    (finite, orthonormal rotation with det 1: ``check_poses``)."""
    rows = read_numbers(path, 12, "12 numbers (a row-major 3x4 world_T_cam)")
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    poses[:, :3, :] = rows.reshape(-1, 3, 4)
    return check_poses(poses, path, line_numbers(path))


def _image_count(folder: Path) -> int | None:
    """Images in ``folder``; None when there is no such folder."""
    if not folder.is_dir():
        return None
    return sum(1 for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)


class KittiOdometry(SequenceDataset):
    """One KITTI odometry sequence seen by camera 0 (left grey) or 2 (left colour), or 1/3 (right)."""

    name = "kitti"

    def __init__(
        self,
        root: str | Path,  # the KITTI odometry folder, holding sequences/ and optionally poses/ (mandatory)
        sequence="00",  # the sequence number, 00-21 (poses/ has ground truth for 00-10)
        # 2 (left colour, the paper's) where image_2 holds the whole sequence, else 0 (left grey), saying so;
        # or 0-3 (0, 1: left, right grey; 2, 3: left, right colour)
        camera: int | str = "auto",
        start: int = 0,  # the first raw frame used (0: the sequence's first)
        end: int | None = None,  # the raw frame the selection stops before (exclusive; null: the sequence's end)
        stride: int = 1,  # every this many raw frames from start (1: all)
    ):
        self.root = expand(root, "data.root")
        try:
            self.sequence = f"{int(sequence):02d}"
        except ValueError:
            raise DatasetError(f"data.sequence={sequence!r} is not a KITTI sequence number such as 00 or 06") from None
        if camera == "auto":
            camera = self._colour_if_there()
        if camera not in (0, 1, 2, 3):
            raise DatasetError(f"data.camera={camera!r}: KITTI cameras are 0, 1 (grey) and 2, 3 (colour), or auto")
        self.camera = int(camera)
        super().__init__(start, end, stride)

    def _colour_if_there(self) -> int:
        """Camera 2 where its folder holds the whole sequence, else camera 0 and why (an empty or partly
        unpacked image_2 would otherwise fail, or end the run early, on a sequence camera 0 can run)."""
        folder = self.root / "sequences" / self.sequence
        colour, grey = (_image_count(folder / f"image_{c}") for c in (2, 0))
        if colour and (grey is None or colour == grey):
            return 2
        why = ("no colour camera" if colour is None else "an empty colour folder" if not colour
               else f"{colour} colour images against {grey} grey ones")
        log.warning("KITTI %s has %s (%s): using the grey camera 0, so renders are scored in grey "
                    "(data.camera=0 says this is meant)", self.sequence, why, folder / "image_2")
        return 0

    def _index(self) -> SequenceIndex:
        folder = self.root / "sequences" / self.sequence
        calib_path = folder / "calib.txt"
        if not calib_path.is_file():
            raise DatasetError(f"calibration {calib_path} does not exist: check data.root and data.sequence "
                               "(every KITTI sequence ships a calib.txt)")
        calib = read_calib_rows(calib_path)
        P = calib_matrix(calib, f"P{self.camera}", (3, 4), calib_path)
        images = [str(p) for p in list_images(folder / f"image_{self.camera}")]
        intrinsics = make_intrinsics(P[:, :3], check_image_sizes(images), calib_path)

        times_path = folder / "times.txt"
        if times_path.is_file():
            timestamps = read_numbers(times_path, 1, "one time in seconds")[:, 0]
            check_same_length("timestamps", times_path, len(timestamps), len(images))
        else:
            timestamps = np.arange(len(images)) / KITTI_FPS

        gt = None
        poses_path = self.root / "poses" / f"{self.sequence}.txt"
        if poses_path.is_file():
            gt = read_kitti_poses(poses_path)
            check_same_length("ground-truth poses", poses_path, len(gt), len(images))
            if self.camera != 0:
                gt = gt @ rectified_offset(calib_matrix(calib, "P0", (3, 4), calib_path), P)
        return SequenceIndex(images=images, timestamps=timestamps, intrinsics=intrinsics, gt_poses=gt)
