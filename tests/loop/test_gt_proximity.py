"""The oracle loop detector: loops at the true revisits, with the true relative pose."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from loop_helpers import true_revisits

from giga.errors import ConfigError, DatasetError
from giga.geometry import inverse
from giga.loop.gt_proximity import GroundTruthProximity
from giga.testing.contracts import keyframes_from, synthetic_frames


def test_one_loop_at_the_revisit_with_the_true_pose(street_keyframes):
    detector = GroundTruthProximity(min_gap=30)
    loops = [loop for kf in street_keyframes for loop in detector.add_keyframe(kf)]
    truth = true_revisits(street_keyframes, 30)
    assert len(loops) == 1 and loops[0].query_id == min(truth)  # the first revisit; NMS drops the rest
    q, m = street_keyframes[loops[0].query_id], street_keyframes[loops[0].match_id]
    assert np.allclose(loops[0].match_T_query, inverse(m.frame.gt_pose) @ q.frame.gt_pose)
    no_nms = GroundTruthProximity(min_gap=30, nms_radius=0)
    every = [loop.query_id for kf in street_keyframes for loop in no_nms.add_keyframe(kf)]
    assert every == sorted(truth)  # without NMS every revisiting keyframe closes a loop


def test_needs_ground_truth_and_sane_settings():
    assert GroundTruthProximity.requires == frozenset({"gt_poses"})
    kf = keyframes_from(synthetic_frames())[0]
    with pytest.raises(DatasetError, match="needs ground-truth poses"):
        GroundTruthProximity().add_keyframe(replace(kf, frame=replace(kf.frame, gt_pose=None)))
    with pytest.raises(ConfigError, match="gt_proximity"):
        GroundTruthProximity(max_distance_m=0)
