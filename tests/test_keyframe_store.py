"""Keyframes with only the newest few in memory: rebuilt exactly, and a run that cannot tell the difference."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from giga.backend.sim3 import Sim3Backend
from giga.data.synthetic import SyntheticStreet
from giga.depth.ground_truth import GroundTruthDepth
from giga.eval.views import evaluate_views
from giga.keyframe_store import KeyframeStore
from giga.loop.dbow import DBoWLoopDetector
from giga.map.hash_lod.map import HashLoDMap
from giga.pipeline import Components, Pipeline
from giga.renderer.renderers import CpuRenderer
from giga.testing.contracts import keyframes_from
from giga.tracker.ground_truth import GroundTruthTracker
from giga.types import DepthPrediction


@pytest.fixture(scope="module")
def street():
    return SyntheticStreet(n_frames=40, width=160, height=48)


def with_network_depth(kf):
    """A keyframe as a depth network leaves it: depth and confidence no dataset can give back."""
    rng = np.random.default_rng(kf.id)
    depth = (kf.depth.depth * rng.uniform(0.9, 1.1, kf.depth.depth.shape)).astype(np.float32)
    return replace(kf, depth=DepthPrediction(depth, is_metric=False, source="net",
                                             confidence=rng.random(depth.shape, dtype=np.float32)))


def test_old_keyframes_leave_memory_and_come_back_exactly(street, tmp_path):
    originals = [with_network_depth(kf) for kf in keyframes_from(list(street), step=4)]
    store = KeyframeStore(street.frame, tmp_path, resident=3)
    for kf in originals:
        store.append(kf)
    assert len(store) == len(originals) and store.n_resident == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"keyframe_{i:06d}.npz" for i in range(len(originals) - 3)]
    assert store._keyframes[0].frame.image.size == 0  # really dropped, not only copied to disk
    for original, rebuilt in zip(originals, store, strict=True):
        assert rebuilt.id == original.id and rebuilt.frame.index == original.frame.index
        np.testing.assert_array_equal(rebuilt.frame.image, original.frame.image)
        np.testing.assert_array_equal(rebuilt.frame.gt_depth, original.frame.gt_depth)
        np.testing.assert_array_equal(rebuilt.depth.depth, original.depth.depth)
        np.testing.assert_array_equal(rebuilt.depth.confidence, original.depth.confidence)
        assert rebuilt.depth.is_metric is False and rebuilt.depth.source == "net"
        np.testing.assert_array_equal(rebuilt.pose, original.pose)
    assert [kf.id for kf in store[1:3]] == [1, 2] and store.frame_index(0) == 0


def test_a_corrected_pose_is_the_keyframes_and_survives_a_checkpoint(street, tmp_path):
    from giga.checkpoint import decode, encode

    store = KeyframeStore(street.frame, tmp_path, resident=1)
    for kf in keyframes_from(list(street), step=8):
        store.append(kf)
    corrected = store.pose(1).copy()
    corrected[:3, 3] += [0.5, 0.0, -1.0]  # the backend's correction after a loop
    store.set_pose(1, corrected)
    np.testing.assert_array_equal(store.posed(1).pose, corrected)
    assert not np.array_equal(store[1].pose, corrected)  # the keyframe as tracked stays as it was made
    back = KeyframeStore(street.frame, tmp_path, resident=1)
    back.load_state_dict(decode(encode(store.state_dict())))
    np.testing.assert_array_equal(back.poses(), store.poses())
    np.testing.assert_array_equal(back.posed(1).pose, corrected)


def test_a_frame_that_cannot_be_read_again_is_one_sentence(street, tmp_path):
    store = KeyframeStore(lambda i: None, tmp_path, resident=1)
    for kf in keyframes_from(list(street)[:2]):
        store.append(kf)
    with pytest.raises(RuntimeError, match="cannot re-read frame 0 .keyframe 0. from the dataset"):
        store[0]


def test_a_bounded_store_needs_a_loader_and_keyframes_in_order(street, tmp_path):
    with pytest.raises(ValueError, match="frame loader"):
        KeyframeStore(None, tmp_path, resident=2)
    store = KeyframeStore()
    with pytest.raises(ValueError, match="in order"):
        store.append(keyframes_from(list(street)[:2])[1])


def run(street, keyframes):
    components = Components(tracker=GroundTruthTracker(min_translation_m=2.0), depth=GroundTruthDepth(),
                            map=HashLoDMap(device="cpu", iterations=2, refine_iterations=20, render_width=160,
                                          threads=1),
                            renderer=CpuRenderer(), loop=DBoWLoopDetector(asynchronous=False, min_gap=5),
                            backend=Sim3Backend())
    try:
        result = Pipeline(components, heldout_every=2).run(street, keyframes)
        views = evaluate_views(components.map, components.renderer, result.keyframes,
                               result.heldout_views(), render_width=160, use_lpips=False)
    finally:
        components.close()
    return result, views


def test_a_run_with_two_keyframes_in_memory_equals_one_with_all(street, tmp_path):
    whole, whole_views = run(street, None)
    bounded, bounded_views = run(street, KeyframeStore(street.frame, tmp_path, resident=2))
    assert bounded.completed and len(bounded.keyframes) >= 10 and bounded.keyframes.n_resident == 2
    assert len(bounded.heldout) == len(whole.heldout) > 0
    np.testing.assert_array_equal(bounded.poses(), whole.poses())
    timeless = [[{k: v for k, v in stats.items() if not k.endswith("s_per_iteration")} for stats in r.map_stats]
                for r in (bounded, whole)]
    assert timeless[0] == timeless[1]  # every mapping step and the refinement saw the same targets
    assert bounded_views == whole_views
