"""Metric depth survives giga's resampling and cache: checked on real KITTI LiDAR ground truth."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from giga.depth.cache import DepthCache
from giga.depth.resize import resize_depth
from giga.depth.unidepth import to_prediction
from giga.frame_cache import cache_key
from giga.types import DepthPrediction, Frame, Intrinsics


@pytest.fixture(scope="module")
def kitti_frame(test_data: Path) -> Frame:
    """The first ``kitti_depth_demo`` frame: RGB, sparse depth (PNG value / 256 = metres), camera."""
    root = test_data / "kitti_depth_demo"
    if not (root / "test_annotations.json").is_file():
        pytest.skip(f"kitti_depth_demo not found under {test_data}")
    entry = json.loads((root / "test_annotations.json").read_text())["files"][0]
    name = Path(entry["rgb"]).name
    image = cv2.cvtColor(cv2.imread(str(root / "rgb" / name)), cv2.COLOR_BGR2RGB)
    depth = cv2.imread(str(root / "depth" / name), cv2.IMREAD_UNCHANGED).astype(np.float32) / entry["depth_scale"]
    fx, fy, cx, cy = entry["cam_in"]
    h, w = depth.shape
    return Frame(0, 0.0, image, Intrinsics(fx, fy, cx, cy, w, h), gt_depth=depth, source=name)


def median_relative_error(estimate: np.ndarray, truth: np.ndarray) -> float:
    both = (truth > 0) & (estimate > 0)
    assert both.sum() > 0.9 * (truth > 0).sum(), "resampling lost measurements"
    return float(np.median(np.abs(estimate[both] - truth[both]) / truth[both]))


def test_the_demo_depth_is_metric(kitti_frame):
    valid = kitti_frame.gt_depth[kitti_frame.gt_depth > 0]
    assert valid.size > 50_000 and 5 < np.median(valid) < 30 and valid.max() < 100  # a street, in metres


@pytest.mark.parametrize("factor", [2, 3])
def test_down_and_back_up_keeps_metres(kitti_frame, factor):
    truth = kitti_frame.gt_depth
    h, w = truth.shape
    small = resize_depth(truth, w // factor, h // factor)
    assert median_relative_error(resize_depth(small, w, h), truth) < 0.01


def test_network_sized_output_maps_back_in_metres(kitti_frame):
    """Ground truth posing as UniDepth's output at a 621-wide input goes back to the frame intact."""
    truth = kitti_frame.gt_depth
    small = resize_depth(truth, 621, 188)
    camera = kitti_frame.intrinsics.scaled(621, 188)
    pred = to_prediction({"depth": small[None], "intrinsics": camera.K}, kitti_frame, True, "gt")
    assert median_relative_error(pred.depth, truth) < 0.01
    assert pred.intrinsics.fx == pytest.approx(kitti_frame.intrinsics.fx)
    assert pred.intrinsics.cy == pytest.approx(kitti_frame.intrinsics.cy)


def test_cache_round_trip_is_exact_on_real_depth(kitti_frame, tmp_path):
    cache = DepthCache(tmp_path)
    key = cache_key("gt", "kitti_depth_demo", kitti_frame.image)
    cache.put(key, DepthPrediction(kitti_frame.gt_depth, source="gt"))
    np.testing.assert_array_equal(cache.get(key).depth, kitti_frame.gt_depth)
