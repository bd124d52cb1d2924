"""The hierarchical hash LoD map: LoD selection, expansion, loop-closure updates, export, optimisation."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from giga.errors import ConfigError
from giga.geometry import make_pose, so3_exp
from giga.interfaces import Renderer
from giga.map.expansion import BadDepthWarning
from giga.map.hash_lod.lod import lod_mask
from giga.map.hash_lod.map import HashLoDMap, load_ply
from giga.testing.contracts import MapContract, keyframes_from, synthetic_frames
from giga.types import Camera, DepthPrediction, Intrinsics, PoseUpdates, RenderOutput, TrackResult

SMALL = dict(lod=dict(voxel_sizes=[0.2, 0.5, 2.0], bands=[8.0, 16.0]))  # the synthetic street spans all three levels


def available_renderer() -> Renderer:
    """The native CPU rasteriser where it can be built, else the pure-torch reference."""
    from giga.renderer.rasterize_cpu import build_problem
    from giga.renderer.renderers import CpuRenderer, TorchRenderer

    return CpuRenderer() if build_problem() is None else TorchRenderer()


@pytest.fixture(autouse=True)
def one_torch_thread():
    """These tensors are tiny; on a shared machine torch's spinning intra-op threads only stall."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


_CPU_PRESET = OmegaConf.load(Path(__file__).parents[2] / "conf" / "map" / "hash_lod_cpu.yaml")
#: giga's additions to the paper's map that draw a new anchor at once, as the CPU preset turns them on
ADDITIONS = {"decoder": dict(_CPU_PRESET.decoder), "insertion": {"patch_offsets": _CPU_PRESET.insertion.patch_offsets}}


def with_additions(**insertion) -> dict:
    """Keyword settings of a map with giga's additions, and these ``insertion`` settings."""
    return {"decoder": ADDITIONS["decoder"], "insertion": {**ADDITIONS["insertion"], **insertion}}


def make_map(**kwargs) -> HashLoDMap:
    return HashLoDMap(**{"device": "cpu", "iterations": 2, **kwargs})


def keyframes(n=8, width=120, height=36, step=2):
    return keyframes_from(synthetic_frames(n, width, height), step=step)


def photometric(map_, renderer, kfs, width) -> tuple[float, float]:
    """Mean colour L1 and PSNR of the map's renders against the keyframes (no exposure)."""
    from giga.map.views import ViewCache

    cache, l1s, psnrs = ViewCache(width, "cpu"), [], []
    for kf in kfs:
        view = cache.view(kf)
        with torch.no_grad():
            color = renderer.render(map_.gaussians_for(view.camera), view.camera).color.clamp(0, 1)
        l1s.append(float((color - view.image).abs().mean()))
        psnrs.append(float(-10 * torch.log10(((color - view.image) ** 2).mean())))
    return float(np.mean(l1s)), float(np.mean(psnrs))


class TestHashLoDMap(MapContract):
    renderer_factory = staticmethod(available_renderer)

    def make(self):
        return make_map()


# -- configuration --------------------------------------------------------------------------------
def test_levels_truncate_sizes_and_bands():
    m = make_map(lod={"levels": 1})
    assert m.voxel_sizes == [0.1] and m.bands == []
    assert make_map(lod={"levels": 3}).bands == [20.0, 40.0]
    with pytest.raises(ConfigError, match="map.lod.levels"):
        make_map(lod={"levels": 6})
    with pytest.raises(ConfigError, match="map.lod.bands"):
        make_map(lod={"voxel_sizes": [0.1, 1.0], "bands": [10.0, 20.0]})


def test_single_level_map_takes_every_point():
    kf = keyframes()[0]
    m = make_map(lod={"levels": 1})
    m.insert(kf)
    assert m.stats()["n_anchors_per_level"] == [m.stats()["n_anchors"]] and m.stats()["n_anchors"] > 0


# -- LoD selection ---------------------------------------------------------------------------------
def test_lod_mask_follows_the_paper():
    bands = torch.tensor([20.0, 40.0, 80.0, 160.0])
    distance = torch.tensor([5.0, 5.0, 20.0, 39.9, 40.0, 100.0, 159.0, 160.0, 1e4])
    level = torch.tensor([0, 1, 1, 1, 2, 3, 3, 4, 4])
    expected = torch.tensor([True, False, True, True, True, True, True, True, True])
    assert torch.equal(lod_mask(distance, level, bands), expected)
    assert not lod_mask(torch.tensor([100.0]), torch.tensor([2]), bands).any()


def test_select_needs_matching_band_and_visibility():
    m = make_map()
    # One anchor per level straight ahead at 10, 30, 60, 120, 300 m (each inside its own band), a
    # level-0 anchor at 30 m (wrong band), and a level-0 anchor behind the camera.
    for level, z in enumerate([10.0, 30.0, 60.0, 120.0, 300.0]):
        m._add_anchors(np.array([[0.0, 0.0, z]]), level, 0)
    m._add_anchors(np.array([[0.0, 0.0, 30.0], [0.0, 0.0, -10.0]]), 0, 0)
    camera = Camera(np.eye(4), Intrinsics(50, 50, 32, 24, 64, 48))
    assert m.select(camera).tolist() == [0, 1, 2, 3, 4]
    m.gaussians_for(camera)
    assert m.stats()["frustum_anchors"] == [1, 1, 1, 1, 1]
    # Turned 90 degrees away, nothing is in view.
    away = Camera(make_pose(so3_exp(np.array([0.0, np.pi / 2, 0.0])), [0, 0, 0]), camera.intrinsics)
    assert len(m.select(away)) == 0


# -- expansion -------------------------------------------------------------------------------------
def test_expansion_respects_bands_and_levels():
    kf = keyframes()[0]
    m = make_map(**SMALL)
    m.insert(kf)
    per_level = m.stats()["n_anchors_per_level"]
    assert all(n > 0 for n in per_level), per_level
    distance = (m.positions - torch.as_tensor(kf.pose[:3, 3], dtype=torch.float32)).norm(dim=1)
    lo, hi = np.array([0.0, 8.0, 16.0]) * 0.95, np.array([8.0, 16.0, np.inf]) * 1.05
    for level, eps in enumerate(m.voxel_sizes):
        d = distance[m.levels == level].numpy()
        half_diagonal = eps * np.sqrt(3) / 2  # anchors sit at voxel centres, points anywhere inside
        assert d.min() >= lo[level] - half_diagonal and d.max() < hi[level] + half_diagonal


def test_inserting_a_keyframe_twice_adds_nothing():
    kf = keyframes()[0]
    m = make_map(**SMALL)
    m.insert(kf)
    n = m.stats()["n_anchors"]
    m.insert(kf)
    assert m.stats()["n_anchors"] == n


def test_existing_voxels_are_skipped_and_never_duplicated():
    kfs = keyframes(step=1)[:3]
    alone = make_map(**SMALL)
    alone.insert(dataclasses.replace(kfs[1], id=0))
    m = make_map(**SMALL)
    m.insert(kfs[0])
    before = m.stats()["n_anchors"]
    m.insert(kfs[1])
    added = m.stats()["n_anchors"] - before
    assert 0 < added < alone.stats()["n_anchors"]  # the overlap with keyframe 0 is not added again
    for level, eps in enumerate(m.voxel_sizes):
        coords = np.floor(m.positions[m.levels == level].numpy() / eps).astype(np.int64)
        assert len(np.unique(coords, axis=0)) == len(coords)


@pytest.mark.parametrize("bad", ["nan", "inf", "zeros", "empty"])
def test_bad_depth_inserts_nothing_and_warns(bad):
    kf = keyframes()[0]
    depth = kf.depth.depth.copy()
    if bad == "nan":
        depth[3, 5] = np.nan
    elif bad == "inf":
        depth[:, :4] = np.inf
    elif bad == "zeros":
        depth[:] = 0
    else:
        depth = np.zeros((0, 0), np.float32)
    m = make_map()
    with pytest.warns(BadDepthWarning):
        m.insert(dataclasses.replace(kf, depth=DepthPrediction(depth)))
    assert m.stats()["n_anchors"] == 0
    assert m.params.all_finite()


def test_landmarks_grow_the_map_without_depth():
    kf = keyframes()[0]
    v, u = np.nonzero(kf.frame.gt_depth > 0)
    z = kf.frame.gt_depth[v, u]
    K = kf.frame.intrinsics
    landmarks = np.stack([(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z], 1)[::50]
    landmarks = np.concatenate([landmarks, [[np.nan, 0, 1], [0, 0, -1]]])  # junk is dropped
    track = TrackResult(kf.pose, True, landmarks=landmarks)
    m = make_map(insertion={"fill_landmarks": False})  # the landmarks themselves, not a depth map filled between them
    m.insert(dataclasses.replace(kf, depth=None, track=track))
    assert 0 < m.stats()["n_anchors"] <= 2 * (len(landmarks) - 2)  # a point near a switch feeds two levels
    with pytest.warns(BadDepthWarning):
        m.insert(dataclasses.replace(kf, id=1, depth=None))


# -- loop closure ------------------------------------------------------------------------------------
def test_pose_update_moves_anchors_and_their_offsets():
    kf = keyframes()[0]
    m = make_map(**SMALL)
    m.insert(kf)
    g = torch.Generator().manual_seed(0)
    m.params.set_rows("offset", slice(None), torch.randn(m.params["offset"].shape, generator=g))
    # 90 degrees about z plus a translation on every grid: voxel centres land on voxel centres, so
    # no two anchors merge and their order is kept.
    correction = make_pose(so3_exp(np.array([0.0, 0.0, np.pi / 2])), [40.0, -2.0, 6.0])
    gaussian_centres = m.positions[:, None] + m.params["offset"].detach() * torch.exp(m.params["scaling"][:, None, :3])
    before = m.positions.clone().double()
    n = m.stats()["n_anchors"]
    m.apply_pose_updates(PoseUpdates((0,), kf.pose[None], (correction @ kf.pose)[None]))
    assert m.stats()["n_anchors"] == n
    R, t = torch.as_tensor(correction[:3, :3]), torch.as_tensor(correction[:3, 3])
    assert torch.allclose(m.positions.double(), before @ R.T + t, atol=1e-4)
    after = m.positions[:, None] + m.params["offset"].detach() * torch.exp(m.params["scaling"][:, None, :3])
    assert torch.allclose(after.double(), gaussian_centres.double() @ R.T + t, atol=1e-4)
    assert np.allclose(m.keyframes.centres[0].numpy(), (correction @ kf.pose)[:3, 3], atol=1e-4)


def test_sim3_update_scales_anchors():
    m = make_map(lod={"levels": 1})
    m.keyframes.register(keyframes()[0])
    m._add_anchors(np.array([[1.05, 2.05, 3.05]]), 0, 0)
    old = np.eye(4)
    new = make_pose(np.eye(3), [0.0, 0.0, 0.0], scale=2.0)
    m.apply_pose_updates(PoseUpdates((0,), old[None], new[None]))
    assert torch.allclose(m.positions, torch.tensor([[2.1, 4.1, 6.1]]), atol=1e-5)
    assert torch.allclose(torch.exp(m.params["scaling"]), torch.full((1, 6), 0.2), atol=1e-6)


def test_pose_update_keeps_the_better_observed_of_anchors_that_meet():
    """Keyframe 1 sees keyframe 0's street from a pose 50 m off (a multiple of every voxel size);
    the correction puts it back, so its anchors fall into keyframe 0's voxels: of two anchors in one
    voxel the one optimised more often stays, whole (its feature, steps and creating keyframe)."""
    kf0 = keyframes()[0]
    shift = make_pose(np.eye(3), [50.0, 0.0, 0.0])
    kf1 = dataclasses.replace(kf0, id=1, pose=shift @ kf0.pose)
    m = make_map()
    m.insert(kf0)
    m.params.set_rows("feature", slice(None), torch.ones(1))
    n0 = m.stats()["n_anchors"]
    m.insert(kf1)
    m.params.set_rows("feature", slice(n0, None), torch.full((1,), 3.0))
    steps = m.params.steps("feature")
    steps[:n0], steps[n0:] = 5, 2  # keyframe 0's anchors were optimised more often than keyframe 1's ...
    steps[n0::2] = 9  # ... but for every other one of keyframe 1's
    assert m.stats()["n_anchors"] > n0
    reference = make_map()  # the same two keyframes inserted where they belong
    reference.insert(kf0)
    reference.insert(dataclasses.replace(kf0, id=1))
    alone = make_map()
    alone.insert(kf0)
    m.apply_pose_updates(PoseUpdates((1,), kf1.pose[None], kf0.pose[None]))
    assert m.stats()["n_anchors_per_level"] == reference.stats()["n_anchors_per_level"]

    def voxels(map_, level, rows=None):
        eps = map_.voxel_sizes[level]
        keep = map_.levels == level if rows is None else (map_.levels == level) & rows
        return {tuple(c) for c in np.floor(map_.positions[keep].numpy() / eps).astype(int)}

    assert all(voxels(m, lvl) == voxels(reference, lvl) for lvl in range(5))
    feature, steps = m.params["feature"].detach()[:, 0], m.params.steps("feature")
    assert set(np.round(feature.numpy(), 4).tolist()) == {1.0, 3.0}  # nothing averaged
    assert torch.equal(m.keyframe_ids[feature == 3.0].unique(), torch.tensor([1]))  # kept whole
    assert set(steps[feature == 1.0].tolist()) == {5} and set(steps[feature == 3.0].tolist()) == {2, 9}
    for level in range(5):  # where keyframe 0 had an anchor, only one of keyframe 1's with more steps replaced it
        shared = voxels(m, level, feature == 3.0) & voxels(alone, level)
        assert shared <= voxels(m, level, (feature == 3.0) & (steps == 9))
    assert len(set().union(*(voxels(m, lvl, feature == 3.0) & voxels(alone, lvl) for lvl in range(5)))) > 0
    # The rebuilt tables hold every voxel: keyframe 1's points, now where they belong, add nothing.
    m.insert(dataclasses.replace(kf0, id=1))
    assert m.stats()["n_anchors"] == reference.stats()["n_anchors"]


# -- appearance, export ----------------------------------------------------------------------------
def test_appearance_embedding_grows_past_any_fixed_size():
    kf = keyframes()[0]
    m = make_map()
    m.insert(kf)
    for i in range(1, 200):
        m.keyframes.register(dataclasses.replace(kf, id=i))
    far = dataclasses.replace(kf, id=10**6)  # ids are not indices into a table
    m.keyframes.register(far)
    assert m.params["appearance"].shape == (201, 64) and m.params["exposure"].shape == (201, 2)
    assert m.keyframes.row(10**6) == 200
    assert len(m.gaussians_for(Camera(far.pose, far.frame.intrinsics))) > 0


def test_ply_round_trip(tmp_path):
    m = make_map(**SMALL)
    m.insert(keyframes()[0])
    path = tmp_path / "map.ply"
    m.save(str(path))
    saved, loaded = m.all_gaussians(), load_ply(str(path))
    assert len(loaded) == len(saved) > 0
    for field in ("means", "quats", "scales", "opacities", "colors"):
        assert torch.allclose(getattr(loaded, field), getattr(saved, field), atol=1e-5, rtol=1e-4), field
    header = path.read_bytes().split(b"end_header")[0].decode()
    assert "f_rest" not in header and "property float rot_3" in header  # SH degree 0: no zero bands


# -- optimisation ----------------------------------------------------------------------------------
class _Poisoned(Renderer):
    """Renders normally except call ``bad``, whose colour is NaN."""

    def __init__(self, inner: Renderer, bad: int):
        self.inner, self.bad, self.calls = inner, bad, 0

    def render(self, gaussians, camera, background=(0.0, 0.0, 0.0)):
        out = self.inner.render(gaussians, camera, background)
        self.calls += 1
        if self.calls == self.bad:
            return RenderOutput(out.color * float("nan"), out.depth, out.alpha, out.n_gaussians)
        return out


def test_growing_keeps_the_adam_state_of_existing_rows():
    from giga.map.params import ParamSet

    grown, plain = ParamSet(), ParamSet()
    for p in (grown, plain):
        p.add("x", torch.zeros(2, 3), lr=0.1, space="anchor")
    grad = torch.tensor([[1.0, -2.0, 0.5], [0.3, 0.0, -1.0]])
    for step in range(3):
        for p in (grown, plain):
            p["x"].grad = grad.clone() if len(p["x"]) == 2 else torch.cat([grad, torch.ones(1, 3)])
            assert p.step({"anchor": torch.arange(len(p["x"]))})
        if step == 0:
            grown.append("x", torch.full((1, 3), 7.0))
    assert torch.allclose(grown["x"][:2], plain["x"])  # same moments and step counts as never grown
    assert torch.allclose(grown["x"][2], torch.full((3,), 7.0 - 2 * 0.1), atol=1e-5)  # fresh Adam: lr per step
    grown["x"].grad = torch.ones(3, 3)
    before = grown["x"].detach().clone()
    grown.step({"anchor": torch.tensor([1])})  # only the rows named move
    assert torch.equal(grown["x"][[0, 2]], before[[0, 2]]) and not torch.equal(grown["x"][1], before[1])


def test_rows_grow_into_spare_capacity_not_a_new_tensor_per_append():
    from giga.map.params import ParamSet

    p = ParamSet()
    p.add("x", torch.zeros(0, 3), lr=0.1, space="anchor")
    storages, rows = set(), []
    for i in range(200):  # a keyframe's anchors at a time
        row = torch.full((5, 3), float(i))
        p.append("x", row)
        rows.append(row)
        storages.add(p["x"].untyped_storage().data_ptr())
    assert len(storages) < 20  # grown by half when full: a few dozen reallocations, not one per append
    assert p["x"].is_leaf and p["x"].requires_grad
    assert torch.equal(p["x"].detach(), torch.cat(rows))
    (p["x"] ** 2).sum().backward()  # a leaf like any other: gradients and steps work on it
    assert p["x"].grad.shape == (1000, 3) and p.step({"anchor": torch.arange(10)})


def test_keeping_rows_compacts_them_in_place_with_their_adam_state(monkeypatch):
    from giga.map import params as params_module
    from giga.map.params import ParamSet

    monkeypatch.setattr(params_module, "KEEP_BLOCK", 7)  # several blocks, one of them partial
    p = ParamSet()
    p.add("x", torch.zeros(0, 2), lr=0.1, space="anchor")
    p.append("x", torch.arange(100, dtype=torch.float32).reshape(50, 2))
    p["x"].grad = torch.ones(50, 2)
    assert p.step({"anchor": torch.arange(0, 50, 3)})  # every third row has Adam state
    before = p["x"].detach().clone()
    steps, storage = p.steps("x").clone(), p["x"].untyped_storage().data_ptr()
    kept = torch.tensor([0, 2, 3, 9, 10, 11, 30, 31, 32, 33, 34, 35, 36, 37, 49])
    p.keep("anchor", kept)
    assert p["x"].untyped_storage().data_ptr() == storage  # the buffers stay: no copy of the map beside it
    assert torch.equal(p["x"].detach(), before[kept]) and torch.equal(p.steps("x"), steps[kept])
    assert p["x"].is_leaf and p["x"].requires_grad
    p.append("x", torch.full((3, 2), -1.0))  # into the spare rows the compaction left
    assert p["x"].untyped_storage().data_ptr() == storage and len(p["x"]) == 18
    p.keep("anchor", torch.tensor([17, 0, 5]))  # another order: a copy, still right
    assert torch.equal(p["x"].detach(), torch.stack([torch.full((2,), -1.0), before[0], before[kept[5]]]))


def test_non_finite_step_is_rolled_back_and_reported():
    kf = keyframes()[0]
    renderer = available_renderer()
    clean, poisoned = make_map(iterations=2), make_map(iterations=3)
    for m in (clean, poisoned):
        m.insert(kf)
    assert clean.optimize([kf], renderer)["rolled_back"] == 0
    result = poisoned.optimize([kf], _Poisoned(renderer, bad=2))
    assert result["rolled_back"] == 1 and result["iterations"] == 3
    assert poisoned.params.all_finite()
    # The poisoned step left values and Adam state untouched: two good steps either way.
    for name in ("offset", "feature", "scaling", "appearance", "mlp_color.0.weight"):
        assert torch.allclose(poisoned.params[name], clean.params[name], atol=1e-6), name


def test_edge_aware_smoothness_is_free_across_edges():
    from giga.map.losses import edge_aware_smoothness

    depth = torch.ones(6, 8)
    depth[:, 4:] = 5.0  # a step between columns 3 and 4
    edges = torch.zeros(6, 8, dtype=torch.bool)
    assert float(edge_aware_smoothness(depth, edges)) > 0
    edges[:, 4] = True  # Canny marks the step
    assert float(edge_aware_smoothness(depth, edges)) == 0.0


@pytest.mark.parametrize("additions, l1_ratio, psnr_gain", [(False, 0.9, 2.0), (True, 0.6, 3.0)],
                         ids=["paper", "giga_additions"])
def test_mapping_reduces_the_photometric_error(additions, l1_ratio, psnr_gain):
    kfs = keyframes(n=8, step=2)
    renderer = available_renderer()
    m = make_map(iterations=40, loss={"dssim": 0.2, "smooth": 1e-3}, **(with_additions() if additions else {}))
    for kf in kfs:
        m.insert(kf)
    l1_before, psnr_before = photometric(m, renderer, kfs, m.render_width)
    result = m.optimize(kfs, renderer)
    l1_after, psnr_after = photometric(m, renderer, kfs, m.render_width)
    print(f"\nhash LoD map, {len(kfs)} keyframes at 120x36, {m.stats()['n_anchors']} anchors, "
          f"{result['iterations']} steps: L1 {l1_before:.3f} -> {l1_after:.3f}, "
          f"PSNR {psnr_before:.2f} -> {psnr_after:.2f} dB, {result['s_per_iteration']:.3f} s/step")
    assert result["rolled_back"] == 0 and result["loss"] < result["loss_first"]
    assert l1_after < l1_ratio * l1_before and psnr_after > psnr_before + psnr_gain
    m.refine_iterations = 5
    refined = m.refine(kfs, renderer)
    assert refined["iterations"] == 5 and m.params.all_finite()
