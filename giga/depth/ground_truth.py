"""Depth ``gt``: the dataset's own depth maps (synthetic, TUM RGB-D, KITTI depth)."""

from __future__ import annotations

from giga.interfaces import DepthModel
from giga.types import DepthPrediction, Frame


class GroundTruthDepth(DepthModel):
    """Passes the frame's ground-truth depth through; frames without it get None."""

    requires = frozenset({"gt_depth"})
    is_metric = True

    def predict(self, frame: Frame) -> DepthPrediction | None:
        if frame.gt_depth is None:
            return None
        return DepthPrediction(depth=frame.gt_depth, is_metric=True, source="gt")
