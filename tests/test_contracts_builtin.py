"""giga's own components run the same contract tests a third-party component would."""

import importlib.util

import pytest

from giga.backend.gtsam_backend import GtsamBackend
from giga.depth.ground_truth import GroundTruthDepth
from giga.loop.dbow import DBoWLoopDetector
from giga.loop.gt_proximity import GroundTruthProximity
from giga.testing.contracts import BackendContract, DepthModelContract, LoopDetectorContract, TrackerContract
from giga.tracking.ground_truth import GroundTruthTracker


class TestGroundTruthTracker(TrackerContract):
    def make(self):
        return GroundTruthTracker()


class TestGroundTruthDepth(DepthModelContract):
    def make(self):
        return GroundTruthDepth()


class TestDBoWLoopDetector(LoopDetectorContract):
    def make(self):
        return DBoWLoopDetector(min_gap=2, consecutive_hits=1)  # gates low enough that only the checks say no


class TestDBoWLoopDetectorInTheBackground(LoopDetectorContract):
    def make(self):
        return DBoWLoopDetector(min_gap=2, consecutive_hits=1, asynchronous=True)

    def test_drain_returns_a_list(self, component):
        self.test_no_loop_in_a_short_forward_drive(component)
        assert component.drain() == []


class TestGroundTruthProximity(LoopDetectorContract):
    def make(self):
        return GroundTruthProximity(min_gap=2, max_distance_m=0.5)  # the frames are 1 m apart: never this close


@pytest.mark.skipif(importlib.util.find_spec("gtsam") is None,
                    reason="gtsam is not installed: pip install 'giga-slam[gtsam]'")
class TestGtsamBackend(BackendContract):
    def make(self):
        return GtsamBackend()
