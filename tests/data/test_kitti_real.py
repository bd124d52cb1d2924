"""KITTI odometry loader on the real frames 0-50 of sequence 06 (skipped when the data is absent)."""

from __future__ import annotations

import numpy as np
import pytest

from giga.data.kitti import KittiOdometry
from giga.errors import DatasetError


def test_kitti_06(kitti_root):
    ds = KittiOdometry(kitti_root, sequence=6)
    assert len(ds) == 51
    assert ds.intrinsics.fx == pytest.approx(707.0912)
    assert (ds.intrinsics.width, ds.intrinsics.height) == (1226, 370)
    assert ds.gt_poses.shape == (51, 4, 4)
    np.testing.assert_allclose(ds.gt_poses[0], np.eye(4), atol=1e-9)
    frame = ds.frame(0)
    assert frame.image.shape == (370, 1226, 3) and frame.image.dtype == np.uint8
    np.testing.assert_allclose(frame.gt_pose, ds.gt_poses[0])
    np.testing.assert_allclose(ds.timestamps[:3], [0.0, 0.1, 0.2])


def test_kitti_06_has_no_colour_calibration(kitti_root):
    with pytest.raises(DatasetError, match="calib.txt has no P2 row"):
        KittiOdometry(kitti_root, sequence="06", camera=2)
