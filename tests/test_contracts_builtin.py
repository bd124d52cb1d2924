"""giga's own components run the same contract tests a third-party component would."""

from giga.depth.ground_truth import GroundTruthDepth
from giga.testing.contracts import DepthModelContract, TrackerContract
from giga.tracking.ground_truth import GroundTruthTracker


class TestGroundTruthTracker(TrackerContract):
    def make(self):
        return GroundTruthTracker()


class TestGroundTruthDepth(DepthModelContract):
    def make(self):
        return GroundTruthDepth()
