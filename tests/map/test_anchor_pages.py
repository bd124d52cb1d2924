"""The hash LoD map over a budget of anchors in memory: anchors far behind go to disk and come back
as they were, loop corrections included; the map saved or checkpointed holds every anchor."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from giga.checkpoint import load_checkpoint, save_checkpoint
from giga.errors import ConfigError
from giga.geometry import make_pose, so3_exp
from giga.map.hash_lod.map import HashLoDMap
from giga.testing.contracts import keyframes_from, synthetic_frames
from giga.types import Camera, PoseUpdates

SMALL = dict(lod=dict(voxel_sizes=[0.2, 0.5, 2.0], bands=[8.0, 16.0]))
BUDGET = dict(pages=dict(resident_anchors=500, distance=14.0))


@pytest.fixture(scope="module")
def street_keyframes():
    return keyframes_from(synthetic_frames(36, 120, 36), step=3)  # 12 keyframes along the street


def mapped(kfs, **kw) -> HashLoDMap:
    m = HashLoDMap(device="cpu", iterations=0, **SMALL, **kw)
    for kf in kfs:
        m.insert(kf)
    return m


def as_set(m: HashLoDMap) -> np.ndarray:
    """Every Gaussian of the map (means, scales, opacities, colours), sorted: order-free comparison."""
    g = m.all_gaussians()
    rows = torch.cat([g.means, g.scales, g.opacities[:, None], g.colors], dim=1).double().numpy()
    return rows[np.lexsort(rows.T[::-1])]


def absent(m: HashLoDMap, points: np.ndarray) -> int:
    """How many of ``points`` [n, 3] are not anchors in memory."""
    resident = m.positions.numpy()
    return sum(int(np.abs(resident - p).max(axis=1).min() >= 1e-4) for p in points)


def test_a_map_over_budget_keeps_the_same_anchors_partly_on_disk(street_keyframes):
    whole, paged = mapped(street_keyframes), mapped(street_keyframes, **BUDGET)
    try:
        stats = paged.stats()
        # over budget, all that is beyond pages.distance leaves (what is nearer stays, budget or not)
        assert stats["n_anchors_on_disk"] > 0 and len(paged.positions) < 0.6 * len(whole.positions)
        assert stats["n_anchors"] == whole.stats()["n_anchors"]  # paged voxels stay taken: nothing added twice
        np.testing.assert_allclose(as_set(paged), as_set(whole), rtol=0, atol=1e-6)
        # a camera back at the start brings its anchors back, as they were
        start = Camera(street_keyframes[0].pose, street_keyframes[0].frame.intrinsics)
        reach = 0.5 * BUDGET["pages"]["distance"]
        far = np.linalg.norm(whole.positions.numpy() - start.world_T_cam[:3, 3], axis=1) > reach
        near_whole = whole.positions.numpy()[~far]
        assert absent(paged, near_whole) > 0
        paged.gaussians_for(start)
        assert absent(paged, near_whole) == 0
    finally:
        paged.close()


def test_anchors_on_disk_follow_a_loop_correction_made_while_they_were_away(street_keyframes):
    # 90 degrees about z and a translation on every voxel grid: no two anchors merge either way
    correction = make_pose(so3_exp(np.array([0.0, 0.0, np.pi / 2])), [40.0, -2.0, 6.0])
    ids = tuple(range(4))
    old = np.stack([kf.pose for kf in street_keyframes[:4]])
    updates = PoseUpdates(ids, old, np.stack([correction @ p for p in old]))
    whole, paged = mapped(street_keyframes), mapped(street_keyframes, **BUDGET)
    try:
        assert paged.stats()["n_anchors_on_disk"] > 0
        whole.apply_pose_updates(updates)
        paged.apply_pose_updates(updates)
        np.testing.assert_allclose(as_set(paged), as_set(whole), rtol=0, atol=1e-4)
        # the camera back at the corrected start brings the anchors there back, corrected
        start = Camera(correction @ street_keyframes[0].pose, street_keyframes[0].frame.intrinsics)
        distance = np.linalg.norm(whole.positions.numpy() - start.world_T_cam[:3, 3], axis=1)
        near = distance <= 0.5 * BUDGET["pages"]["distance"]
        assert near.sum() > 5 and absent(paged, whole.positions.numpy()[near]) > 0  # some of them on disk
        paged.gaussians_for(start)
        assert absent(paged, whole.positions.numpy()[near]) == 0
        np.testing.assert_allclose(as_set(paged), as_set(whole), rtol=0, atol=1e-4)
    finally:
        paged.close()


def test_a_window_keyframe_whose_region_is_on_disk_is_left_out_not_fetched(street_keyframes):
    from giga.renderer.renderers import CpuRenderer

    paged = mapped(street_keyframes, **BUDGET)
    try:
        first, newest = street_keyframes[0], street_keyframes[-1]
        away = paged._pages.near(first.pose[None, :3, 3], 0.5 * BUDGET["pages"]["distance"])
        assert away  # the first keyframe's region is on disk
        paged.iterations = 1
        figures = paged.optimize([first, newest], CpuRenderer())
        assert figures["iterations"] == 1
        assert set(away) <= set(paged._pages.keys())  # and stays there: not fetched for the step
    finally:
        paged.close()


def test_a_checkpoint_holds_the_pages(street_keyframes, tmp_path):
    paged = mapped(street_keyframes, **BUDGET)
    save_checkpoint(tmp_path / "map.pt", {"map": paged.state_dict()})
    expected = as_set(paged)
    paged.close()  # its pages folder is gone: the checkpoint must hold them
    resumed = HashLoDMap(device="cpu", iterations=0, **SMALL, **BUDGET)
    try:
        resumed.load_state_dict(load_checkpoint(tmp_path / "map.pt")["map"])
        assert resumed.stats()["n_anchors_on_disk"] > 0
        np.testing.assert_array_equal(as_set(resumed), expected)
    finally:
        resumed.close()


def test_a_bad_budget_is_one_sentence():
    with pytest.raises(ConfigError, match="map.pages: resident_anchors must be >= 1"):
        HashLoDMap(device="cpu", pages={"resident_anchors": 0})


def test_in_a_run_folder_checkpoints_refer_to_the_pages_and_keep_them_while_one_needs_them(street_keyframes,
                                                                                            tmp_path):
    from giga.checkpoint import CheckpointError

    folder = tmp_path / "spill" / "map"
    paged = HashLoDMap(device="cpu", iterations=0, **SMALL, **BUDGET)
    paged.keep_files_in(folder)
    temporary = mapped(street_keyframes, **BUDGET)
    try:
        for kf in street_keyframes:
            paged.insert(kf)
        files = set(folder.iterdir())
        assert len(files) == len(paged._pages) > 0
        save_checkpoint(tmp_path / "a.pt", {"map": paged.state_dict()})
        save_checkpoint(tmp_path / "whole.pt", {"map": temporary.state_dict()})
        assert (tmp_path / "a.pt").stat().st_size < 0.8 * (tmp_path / "whole.pt").stat().st_size  # no page copied
        expected = as_set(paged)
        start = Camera(street_keyframes[0].pose, street_keyframes[0].frame.intrinsics)
        paged.gaussians_for(start)  # pages come back into memory ...
        on_disk = set(folder.iterdir())
        released, back = files - on_disk, files - set(paged._pages.files())
        assert back and not released  # ... and stay on disk: checkpoint a refers to them

        resumed = HashLoDMap(device="cpu", iterations=0, **SMALL, **BUDGET)
        resumed.keep_files_in(folder)
        resumed.load_state_dict(load_checkpoint(tmp_path / "a.pt")["map"])
        np.testing.assert_array_equal(as_set(resumed), expected)
        resumed.close()
        assert set(folder.iterdir()) == on_disk  # closing leaves the run's files to the run

        paged.state_dict()  # checkpoint b, about to be written: a may still be the latest on disk
        assert back <= set(folder.iterdir())
        paged.state_dict()  # checkpoint c: b is on disk, and b does not need them
        assert not back & set(folder.iterdir())

        (folder / next(iter(files - back)).name).unlink()
        with pytest.raises(CheckpointError, match="resume the run"):
            HashLoDMap(device="cpu", iterations=0, **SMALL, **BUDGET).load_state_dict(
                load_checkpoint(tmp_path / "a.pt")["map"])  # no run folder given
    finally:
        paged.close()
        temporary.close()
