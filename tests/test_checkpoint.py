"""Checkpoints: a safe file format, and a run continued from one that equals the run never stopped."""

from __future__ import annotations

import random

import numpy as np
import pytest
import torch

from giga.backend.gtsam_backend import GtsamBackend
from giga.backend.sim3 import Sim3Backend
from giga.checkpoint import (
    Appended,
    CheckpointError,
    CheckpointPlan,
    CheckpointWriter,
    Stateful,
    decode,
    encode,
    load_checkpoint,
    parts_folder,
    save_checkpoint,
)
from giga.data.synthetic import SyntheticStreet
from giga.depth.ground_truth import GroundTruthDepth
from giga.keyframe_store import KeyframeStore
from giga.loop.dbow import DBoWLoopDetector
from giga.loop.gt_proximity import GroundTruthProximity
from giga.map.gaussians import GaussianMap
from giga.map.hash_lod.map import HashLoDMap
from giga.map.hash_lod.spatial_hash import VoxelHashTable
from giga.pipeline import Components, Pipeline
from giga.renderer.renderers import CpuRenderer
from giga.tracker.dfvo.tracker import DFVOTracker
from giga.tracker.features.opencv import SIFTFeatures
from giga.tracker.photometric.tracker import PhotometricTracker
from giga.types import Frame, Intrinsics, LoopCandidate


def test_every_kind_of_value_comes_back_exactly(tmp_path):
    frame = Frame(3, 0.5, np.arange(12, dtype=np.uint8).reshape(2, 2, 3), Intrinsics(1.5, 1.5, 1, 1, 2, 2))
    table = VoxelHashTable()
    table.insert(np.array([[1, 2, 3], [4, 5, 6]]))
    values = {"pose": np.random.default_rng(0).normal(size=(4, 4)), "frame": frame, "ids": {3: (1, "a"), (2, 5): None},
              "flags": np.array([True, False]), "tensor": torch.arange(10)[2:5], "table": table,
              "python_rng": random.Random(4), "numpy_rng": np.random.default_rng(5),
              "loop": LoopCandidate(4, 1, 0.5, np.eye(4), 30), "inf": float("inf"), "by_id": {7: True, 2: False}}
    save_checkpoint(tmp_path / "c.pt", values)
    back = load_checkpoint(tmp_path / "c.pt")
    np.testing.assert_array_equal(back["pose"], values["pose"])
    assert back["pose"].dtype == np.float64 and back["ids"] == {3: (1, "a"), (2, 5): None}
    assert back["frame"].intrinsics == frame.intrinsics and back["frame"].image.tobytes() == frame.image.tobytes()
    assert back["tensor"].tolist() == [2, 3, 4] and back["tensor"].untyped_storage().nbytes() == 3 * 8
    assert isinstance(back["table"], VoxelHashTable)
    assert back["table"].lookup(np.array([[4, 5, 6], [0, 0, 0]])).tolist() == [1, -1]
    assert back["python_rng"].random() == values["python_rng"].random()
    assert back["numpy_rng"].random() == values["numpy_rng"].random()
    assert (back["loop"].query_id, back["loop"].match_id, back["loop"].inliers) == (4, 1, 30)
    np.testing.assert_array_equal(back["loop"].match_T_query, np.eye(4))
    assert back["inf"] == float("inf")
    assert back["by_id"] == {7: True, 2: False} and list(back["by_id"]) == [7, 2]


def test_a_checkpoint_names_only_giga_classes(tmp_path):
    forged = encode({"x": VoxelHashTable()})
    forged["tree"]["x"]["class"] = "os:system"  # what a planted file would name
    with pytest.raises(CheckpointError, match="outside giga"):
        decode(forged)
    forged["tree"]["x"]["class"] = "giga.pipeline:Pipeline"  # giga's, but not a state class
    with pytest.raises(CheckpointError, match="not a giga state class"):
        decode(forged)
    (tmp_path / "cut.pt").write_bytes(b"PK\x03\x04 not a whole file")
    with pytest.raises(CheckpointError, match="not a readable giga checkpoint"):
        load_checkpoint(tmp_path / "cut.pt")


def test_small_arrays_share_one_tensor_and_large_ones_keep_their_own(tmp_path):
    small = [np.full((4, 4), i, np.float64) for i in range(2000)]  # a long run's per-frame poses
    large = np.arange(20000, dtype=np.float64)
    encoded = encode({"small": small, "large": large})
    tensors = []

    def collect(value):
        if isinstance(value, torch.Tensor):
            tensors.append(value)
        elif isinstance(value, dict):
            for v in value.values():
                collect(v)
        elif isinstance(value, list):
            for v in value:
                collect(v)

    collect(encoded)
    assert len(tensors) == 2  # the arena, and the large array
    back = decode(encoded)
    assert all(np.array_equal(a, b) for a, b in zip(back["small"], small, strict=True))
    np.testing.assert_array_equal(back["large"], large)
    torch.save({"not": "encoded"}, tmp_path / "old.pt")
    with pytest.raises(CheckpointError, match="not a checkpoint of this version of giga"):
        load_checkpoint(tmp_path / "old.pt")


def test_a_value_that_cannot_be_saved_is_named():
    with pytest.raises(CheckpointError, match=r"state\.worker: a builtins.object cannot be saved"):
        encode({"worker": object()})


def test_a_run_writes_each_appended_item_once(tmp_path):
    path = tmp_path / "checkpoint.pt"
    writer, entries, edges = CheckpointWriter(path), [], []

    def parts() -> dict[str, list]:
        return {p.name: sorted(decode(torch.load(p, weights_only=True))) for p in sorted(parts_folder(path).glob("*"))}

    for step in range(3):
        entries += [np.full(3, 10 * step + i) for i in range(2)]
        if step != 1:  # a list that did not grow adds nothing to the new part
            edges.append((step, step + 1))
        writer.save({"loop": {"entries": Appended(entries)}, "edges": Appended(edges), "step": step})
    assert parts() == {"000001.pt": ["state.edges", "state.loop.entries"], "000002.pt": ["state.loop.entries"],
                       "000003.pt": ["state.edges", "state.loop.entries"]}
    part = decode(torch.load(parts_folder(path) / "000002.pt", weights_only=True))
    assert [e.tolist() for e in part["state.loop.entries"]] == [[10] * 3, [11] * 3]  # the new items only
    back = load_checkpoint(path)
    assert back["step"] == 2 and back["edges"] == [(0, 1), (2, 3)]
    assert [e[0] for e in back["loop"]["entries"]] == [0, 1, 10, 11, 20, 21]

    # A resumed run's writer does not know the old parts: it saves each list whole once, then only
    # what is new, and deletes the parts no checkpoint names.
    writer = CheckpointWriter(path)
    writer.save({"loop": {"entries": Appended(back["loop"]["entries"])}, "edges": Appended(back["edges"]), "step": 3})
    assert parts() == {"000004.pt": ["state.edges", "state.loop.entries"]}
    assert [e[0] for e in load_checkpoint(path)["loop"]["entries"]] == [0, 1, 10, 11, 20, 21]
    save_checkpoint(tmp_path / "plain.pt", {"edges": Appended(edges)})  # a writer of its own: one part
    assert load_checkpoint(tmp_path / "plain.pt") == {"edges": [(0, 1), (2, 3)]}
    (parts_folder(path) / "000004.pt").unlink()
    with pytest.raises(CheckpointError, match=r"000004\.pt is missing .*start a new run"):
        load_checkpoint(path)


@pytest.fixture(scope="module")
def street():
    return SyntheticStreet(n_frames=40, width=320, height=96)


def components() -> Components:
    return Components(tracker=DFVOTracker(SIFTFeatures()), depth=GroundTruthDepth(),
                      map=HashLoDMap(device="cpu", iterations=2, refine_iterations=10, render_width=160, threads=1),
                      renderer=CpuRenderer(), loop=DBoWLoopDetector(asynchronous=False, min_gap=5),
                      backend=Sim3Backend())


def run(street, frames, store, plan=None, resume=None):
    c = components()
    try:
        result = Pipeline(c, heldout_every=2, checkpoint=plan).run(frames, store, resume=resume)
        params = {name: e.value.detach().clone() for name, e in c.map.params._entries.items()}
    finally:
        c.close()
    return result, params


def test_a_resumed_run_equals_the_run_never_stopped(street, tmp_path):
    whole, whole_params = run(street, street, KeyframeStore(street.frame, tmp_path / "a", resident=2))
    assert whole.completed and len(whole.keyframes) >= 5
    spill = tmp_path / "b"
    plan = CheckpointPlan(tmp_path / "checkpoint.pt", every_keyframes=2)
    kf_frames = [r.index for r in whole.frames if r.is_keyframe]
    stopped_at = kf_frames[4] + 2  # 2 checkpoints (every 2 keyframes), then one keyframe more
    # a run that stops there (its end-of-run work comes after the checkpoint, which it leaves alone)
    run(street, (f for f in street.frames(0) if f.index < stopped_at), KeyframeStore(street.frame, spill, resident=2),
        plan)
    state = load_checkpoint(plan.path)
    n_saved = len(state["result"]["frames"]) + len(state["result"]["frames_to_settle"])
    assert state["next_index"] < stopped_at and n_saved == state["next_index"]
    resumed, resumed_params = run(street, street.frames(state["next_index"]),
                                  KeyframeStore(street.frame, spill, resident=2), resume=state)
    assert resumed.completed and len(resumed.frames) == len(whole.frames)
    np.testing.assert_array_equal(resumed.poses(), whole.poses())
    timeless = [[{k: v for k, v in stats.items() if not k.endswith("s_per_iteration")} for stats in r.map_stats]
                for r in (resumed, whole)]
    assert timeless[0] == timeless[1]
    assert [(lp.query_id, lp.match_id) for lp in resumed.loops] == [(lp.query_id, lp.match_id) for lp in whole.loops]
    for name, value in whole_params.items():
        torch.testing.assert_close(resumed_params[name], value, rtol=0, atol=0, msg=name)


def test_what_the_dataset_skipped_before_a_checkpoint_is_resumed_with_it(tmp_path):
    from giga.tracker.ground_truth import GroundTruthTracker

    plan = CheckpointPlan(tmp_path / "checkpoint.pt", every_keyframes=2)
    first = SyntheticStreet(n_frames=20, width=160, height=48)
    first.skipped_frames.append("frame_0003.png")  # as an unreadable file leaves it
    Pipeline(Components(tracker=GroundTruthTracker()), checkpoint=plan).run(first, dataset=first)
    state = load_checkpoint(plan.path)
    again = SyntheticStreet(n_frames=20, width=160, height=48)
    Pipeline(Components(tracker=GroundTruthTracker()), checkpoint=plan).run(
        again.frames(state["next_index"]), resume=state, dataset=again)
    assert again.skipped_frames == ["frame_0003.png"]


def _same(a, b) -> bool:
    if type(a) is not type(b):
        return False
    if isinstance(a, np.ndarray):
        return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    if isinstance(a, torch.Tensor):
        return a.shape == b.shape and a.dtype == b.dtype and bool(torch.equal(a, b))
    if isinstance(a, (list, tuple)) or type(a).__name__ == "deque":
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if hasattr(a, "__dict__") and not isinstance(a, type):
        return _same(vars(a), vars(b))
    try:
        return bool(a == b)
    except Exception:
        return a is b


def _unsaved_changes(fresh, used, where: str) -> list[str]:
    """Attributes a run changed that ``STATE`` does not save (nor ``TRANSIENT`` names), nested ones too."""
    missing = []
    for name, value in vars(used).items():
        if name in type(used).TRANSIENT:
            continue
        before = getattr(fresh, name, None)
        if name not in type(used).STATE and not _same(before, value):
            missing.append(f"{where}.{name}")
        elif isinstance(value, Stateful) and isinstance(before, Stateful) and type(value).STATE:
            missing += _unsaved_changes(before, value, f"{where}.{name}")
    return missing


def other_components() -> Components:
    """The other built-in tracker, map, loop detector and backend."""
    return Components(tracker=PhotometricTracker(iterations=5, first_pose="gt"), depth=GroundTruthDepth(),
                      map=GaussianMap(device="cpu", iterations=2, render_width=160), renderer=CpuRenderer(),
                      loop=GroundTruthProximity(min_gap=2, max_distance_m=50, max_angle_deg=90),
                      backend=GtsamBackend())


@pytest.mark.parametrize("make", [components, other_components], ids=["dfvo-hash_lod-dbow-sim3",
                                                                      "photometric-gaussians-gt_proximity-gtsam"])
def test_every_attribute_a_run_changes_is_saved(street, make):
    used, fresh = make(), make()
    try:
        result = Pipeline(used, heldout_every=2).run(street if make is components else list(street)[:12])
        assert result.completed and len(result.keyframes) >= 2
        for group, component in used.items():
            if isinstance(component, Stateful):
                assert _unsaved_changes(getattr(fresh, group), component, group) == []
    finally:
        used.close()
        fresh.close()


def test_plain_lists_are_saved_as_one_string_and_come_back_exactly():
    plain = [{"n_matches": 500, "model": "E", "scale": 0.1 + 0.2, "ok": True, "far": float("inf")}, [1, 2.5, None]]
    not_plain = [(1, 2), np.float64(0.5), float("nan"), {3: "int key"}]
    encoded = encode({"plain": plain, "not_plain": not_plain})
    assert set(encoded["tree"]["plain"]) == {"__giga__", "text"}  # one string
    back = decode(encoded)
    assert back["plain"] == plain and type(back["plain"][0]["n_matches"]) is int
    assert back["not_plain"][0] == (1, 2) and type(back["not_plain"][1]) is np.float64
    assert np.isnan(back["not_plain"][2]) and back["not_plain"][3] == {3: "int key"}
