"""Loop detection on the synthetic street: one lap of a ring road, then the start again."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch
from loop_helpers import DriftingTracker, true_revisits
from omegaconf import OmegaConf

from giga.backend.sim3 import Sim3Backend
from giga.depth.ground_truth import GroundTruthDepth
from giga.eval.trajectory import evaluate_trajectory
from giga.geometry import inverse
from giga.loop.dbow import DBoWLoopDetector
from giga.loop.features import OrbSettings, extract_orb
from giga.loop.pictures import write_loop_pictures
from giga.loop.structure import on_depth_edge
from giga.map.hash_lod.map import HashLoDMap
from giga.pipeline import Components, Pipeline
from giga.testing.configs import composed
from giga.testing.contracts import keyframes_from
from giga.testing.poses import pose_error
from giga.types import LoopCandidate

# The lap is 47 keyframes at the gt tracker's 3 m spacing: the authors' 50-keyframe gap is longer than the lap.
GAP = 30


def detect(keyframes, **overrides) -> tuple[DBoWLoopDetector, list[LoopCandidate]]:
    # the authors' three consecutive hits (loop=dbow ships one)
    detector = DBoWLoopDetector(**{"min_gap": GAP, "asynchronous": False, "consecutive_hits": 3, **overrides})
    loops = [loop for kf in keyframes for loop in detector.add_keyframe(kf)]
    return detector, loops


def test_revisit_found_with_a_metric_pose_and_no_false_loop(vocab, street_keyframes):
    detector, loops = detect(street_keyframes)
    truth = true_revisits(street_keyframes, GAP)
    assert truth and min(truth) > 40  # only the end of the lap revisits
    # One revisit event (its keyframes lie within the NMS radius): recall is the share of events found.
    found = [loop for loop in loops if loop.query_id in truth]
    assert len(found) == 1, f"loops {[(c.query_id, c.match_id) for c in loops]}, true revisits {sorted(truth)}"
    assert len(loops) == len(found), "a loop away from the revisit was accepted"
    for loop in loops:
        q, m = street_keyframes[loop.query_id], street_keyframes[loop.match_id]
        gt = inverse(m.frame.gt_pose) @ q.frame.gt_pose
        assert np.linalg.norm(gt[:3, 3]) < 5.0, "the match is not the place the query sees"
        dt, dr = pose_error(loop.match_T_query, gt)
        assert dt < 0.3 and dr < 1.0, f"verified pose off by {dt:.3f} m, {dr:.2f} deg"
        assert np.isclose(np.linalg.det(loop.match_T_query[:3, :3]), 1.0)  # metric depth: scale 1
        assert loop.inliers >= 30


def test_consecutive_hits_gate_needs_that_many_revisiting_keyframes(vocab, street_keyframes):
    _, loops = detect(street_keyframes, consecutive_hits=len(street_keyframes))  # more hits than keyframes
    assert loops == []
    _, single = detect(street_keyframes, consecutive_hits=1)
    near = true_revisits(street_keyframes, GAP, radius_m=6.0)  # one hit accepts the first verified view, 5 m out
    assert single and all(loop.query_id in near for loop in single)
    _, triple = detect(street_keyframes)
    assert min(c.query_id for c in single) < min(c.query_id for c in triple)  # hits delay acceptance


def test_a_wrong_candidate_is_rejected_by_the_geometric_check(vocab, street_keyframes):
    detector, _ = detect(street_keyframes[:20])
    a, b = street_keyframes[2], street_keyframes[15]  # 6 m and 45 m along the lap: different places
    result = detector.verify_pair(a, b)
    assert not result.accepted and result.match_T_query is None
    same = detector.verify_pair(street_keyframes[3], street_keyframes[2])  # control: the check can pass
    assert same.accepted


def test_wrong_candidate_leaves_the_trajectory_and_the_map_as_they_were(vocab, street):
    """A pipeline whose detector is handed a wrong pair keeps every pose: the check stops it before the backend."""
    _, frames = street
    frames = frames[:45]

    class WrongPairDetector(DBoWLoopDetector):  # the real detector, asked about one wrong pair
        def candidates(self, entry):
            return [(0, 1.0)] if entry.id >= 12 else []

    detector = WrongPairDetector(min_gap=1, consecutive_hits=1, asynchronous=False)
    runs, maps = [], []
    for loop in (None, detector):
        maps.append(HashLoDMap(render_width=160, iterations=0, device="cpu"))  # grows from each keyframe's depth
        components = Components(tracker=DriftingTracker(), depth=GroundTruthDepth(), map=maps[-1], loop=loop,
                                backend=Sim3Backend())
        runs.append(Pipeline(components).run(frames))
        components.close()
    assert runs[1].completed and runs[1].loops == []
    assert len(detector.rejected) >= 3  # every query tried the wrong pair and failed
    assert np.array_equal(runs[0].poses(), runs[1].poses())
    assert len(maps[1].positions) > 1000 and torch.equal(maps[0].positions, maps[1].positions)


@pytest.mark.slow
def test_loop_closure_lowers_the_ate_of_a_drifting_run(vocab, street, tmp_path):
    _, frames = street
    ate, results = {}, {}
    for name, loop in (("none", None), ("dbow", DBoWLoopDetector(min_gap=GAP))):  # asynchronous, as in a run
        components = Components(tracker=DriftingTracker(), depth=GroundTruthDepth(), loop=loop, backend=Sim3Backend())
        result = Pipeline(components).run(frames)
        components.close()
        assert result.completed, result.error
        ate[name] = evaluate_trajectory(result.poses(), result.gt_poses(), result.timestamps())["ate_rmse_m"]
        results[name] = (result, components)
    result, components = results["dbow"]
    assert len(result.loops) == 1
    assert ate["dbow"] < 0.5 * ate["none"], ate
    pictures = write_loop_pictures(tmp_path / "loops", result.keyframes, result.loops, components.loop.matched_pixels)
    q, m = result.keyframes[result.loops[0].query_id], result.keyframes[result.loops[0].match_id]
    assert [p.name for p in pictures] == [f"loop_0000_q{q.frame.index:04d}_m{m.frame.index:04d}.png"]


def test_without_depth_landmarks_give_a_sim3_scale(vocab, street_keyframes):
    """depth=none: the keyframes' own landmarks (tracker units) give PnP and the scale between their units."""
    match, query = street_keyframes[0], street_keyframes[47]  # the revisit: frame 141 sees frame 0 from 0.4 m

    def with_landmarks(kf, units):  # the 3D points of the keyframe's corners, as a tracker would triangulate them
        xy = extract_orb(kf.frame.image, OrbSettings(n_features=1000)).keypoints
        u, v = np.round(xy[:, 0]).astype(int), np.round(xy[:, 1]).astype(int)
        z = kf.frame.gt_depth[v, u].astype(np.float64)
        # a corner on a depth edge would be triangulated where it is, not at the depth of the wall behind it
        keep = (z > 0) & ~on_depth_edge(kf.frame.gt_depth, u, v)
        xy, z = xy[keep], z[keep]
        K = kf.frame.intrinsics
        points = np.stack([(xy[:, 0] - K.cx) / K.fx * z, (xy[:, 1] - K.cy) / K.fy * z, z], 1) * units
        return replace(kf, depth=None, track=replace(kf.track, landmarks=points))

    detector = DBoWLoopDetector(asynchronous=False)
    result = detector.verify_pair(with_landmarks(query, 2.0), with_landmarks(match, 1.0))
    assert result.accepted and result.reason == "pnp (landmarks)", result.reason
    scale = np.cbrt(np.linalg.det(result.match_T_query[:3, :3]))
    assert scale == pytest.approx(0.5, rel=0.05)  # query units are half a metre
    truth = inverse(match.frame.gt_pose) @ query.frame.gt_pose
    assert np.linalg.norm(result.match_T_query[:3, 3] - truth[:3, 3]) < 0.3


def test_without_any_structure_the_essential_matrix_gives_the_direction(vocab, street_keyframes):
    match, query = (replace(kf, depth=None) for kf in street_keyframes[2:4])
    result = DBoWLoopDetector(asynchronous=False).verify_pair(query, match)
    assert result.accepted and result.reason.startswith("essential"), result.reason
    truth = inverse(match.frame.gt_pose) @ query.frame.gt_pose
    _, rotation_error = pose_error(result.match_T_query, truth)
    t, t_true = result.match_T_query[:3, 3], truth[:3, 3]
    cos = t @ t_true / (np.linalg.norm(t) * np.linalg.norm(t_true))
    assert rotation_error < 2.0 and cos > np.cos(np.radians(10))  # a weak edge: 3 m of forward motion


def test_a_loop_found_at_the_last_keyframe_reaches_the_backend_through_drain(vocab, street):
    """In the background, a keyframe's own loop comes back at a later call; after the last keyframe only
    ``drain`` (called by the pipeline at the end) can deliver it, and the backend still corrects the poses."""
    _, frames = street
    sync = Pipeline(Components(tracker=DriftingTracker(), depth=GroundTruthDepth(),
                               loop=DBoWLoopDetector(min_gap=GAP, asynchronous=False))).run(frames)
    first = sync.loops[0]
    end = sync.keyframes[first.query_id].frame.index + 1  # the sequence stops right after the loop's keyframe
    runs = {}
    for name, loop in (("none", None), ("background", DBoWLoopDetector(min_gap=GAP))):
        components = Components(tracker=DriftingTracker(), depth=GroundTruthDepth(), loop=loop, backend=Sim3Backend())
        runs[name] = Pipeline(components).run(frames[:end])
        assert loop is None or loop.drain() == []  # the pipeline drained it: nothing left behind
        components.close()
    assert [(c.query_id, c.match_id) for c in runs["background"].loops] == [(first.query_id, first.match_id)]
    assert not np.allclose(runs["background"].poses(), runs["none"].poses())  # the final optimisation ran


def test_sparse_keyframes_find_the_short_revisit_with_the_configured_gates(vocab, street):
    """dfvo keyframes on the street are 12-15 frames apart on straights (median-flow gate; its run on the default
    sequence ends with keyframes at frames 126 and 137): the 10-frame revisit then holds one keyframe. The
    configured gates must find the loop from that single keyframe, with the true pose, and no other."""
    _, frames = street
    keyframes = keyframes_from([frames[0]] + frames[7::13])  # frames 0, 7, 20, ..., 124, 137
    conf = {k: v for k, v in OmegaConf.to_container(composed("loop=dbow").loop).items() if k != "_target_"}
    gap = 8  # the authors' 50 keyframes exceed this 12-keyframe lap
    assert true_revisits(keyframes, gap, radius_m=4.0) == {len(keyframes) - 1}  # only 137, 3 m before frame 0
    detector, loops = detect(keyframes, **{**conf, "min_gap": gap, "asynchronous": False})
    assert [(c.query_id, c.match_id) for c in loops] == [(len(keyframes) - 1, 0)], detector.rejected
    q, m = keyframes[loops[0].query_id], keyframes[loops[0].match_id]
    dt, dr = pose_error(loops[0].match_T_query, inverse(m.frame.gt_pose) @ q.frame.gt_pose)
    assert dt < 0.3 and dr < 1.0, f"verified pose off by {dt:.3f} m, {dr:.2f} deg"


def test_every_accepted_pose_near_the_revisit_is_accurate(vocab, street_keyframes):
    """Views of the start from up to ~20 m away, every (query, match) pair: on these repeated facades the
    inlier gates alone accepted poses 0.5-10 m off; the pose-uncertainty gate must leave only good ones."""
    detector = DBoWLoopDetector(asynchronous=False)
    accepted, rejected_as_undetermined = [], 0
    for qi in range(40, len(street_keyframes)):
        for mi in range(0, 8):
            q, m = street_keyframes[qi], street_keyframes[mi]
            result = detector.verify_pair(q, m)
            rejected_as_undetermined += result.reason.startswith("pose not determined")
            if result.accepted:
                accepted.append(pose_error(result.match_T_query, inverse(m.frame.gt_pose) @ q.frame.gt_pose))
    assert len(accepted) >= 5 and rejected_as_undetermined >= 10  # the gate is exercised both ways
    worst_m, worst_deg = np.max(accepted, axis=0)
    assert worst_m < 0.3 and worst_deg < 1.0, f"worst accepted pose {worst_m:.2f} m, {worst_deg:.2f} deg"


def test_the_database_keeps_no_pixels_of_its_keyframes(vocab, street_keyframes):
    import gc
    import weakref

    detector = DBoWLoopDetector(asynchronous=False, min_gap=GAP)
    images = []
    for kf in street_keyframes[:12]:
        copy = replace(kf, frame=replace(kf.frame, image=kf.frame.image.copy()),
                       depth=replace(kf.depth, depth=kf.depth.depth.copy()))
        images += [weakref.ref(copy.frame.image), weakref.ref(copy.depth.depth)]
        detector.add_keyframe(copy)
        del copy
    gc.collect()
    assert all(ref() is None for ref in images), "the loop database holds keyframe images or depth maps"
    assert len(detector._entries) == 12 and detector._entries[5].view.structure is not None
