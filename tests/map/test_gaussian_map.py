"""The plain explicit Gaussian map (MonoGS-style ablation): growth, loop-closure updates, export, fit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from test_hash_lod import available_renderer, keyframes, photometric

from giga.geometry import make_pose, so3_exp
from giga.map.expansion import BadDepthWarning, keyframe_points
from giga.map.gaussians import GaussianMap, load_ply
from giga.map.views import render_intrinsics
from giga.testing.contracts import MapContract
from giga.types import DepthPrediction, PoseUpdates


@pytest.fixture(autouse=True)
def one_torch_thread():
    """These tensors are tiny; on a shared machine torch's spinning intra-op threads only stall."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def make_map(**kwargs) -> GaussianMap:
    return GaussianMap(**{"device": "cpu", "iterations": 2, **kwargs})


class TestGaussianMap(MapContract):
    renderer_factory = staticmethod(available_renderer)

    def make(self):
        return make_map()


def test_insert_initialises_from_depth_and_image():
    kf = keyframes()[0]
    m = make_map(render_width=60)
    m.insert(kf)
    K = render_intrinsics(kf.frame.intrinsics, 60)
    depth = m._views.view(kf).depth
    n_valid = int((depth > 0).sum())
    cells = int(np.ceil(K.width / 5) * np.ceil(K.height / 5))  # one draw per 5 x 5 cell (1/26 -> 1/25)
    assert 0.85 * n_valid / 25 <= len(m) <= cells
    g = m.gaussians_for(m._views.view(kf).camera)
    assert len(g) == len(m) and m.stats()["n_gaussians_rendered"] == len(m)
    assert torch.allclose(g.opacities, torch.full_like(g.opacities, 0.5))
    z = (g.means - torch.as_tensor(kf.pose[:3, 3], dtype=torch.float32)) @ torch.as_tensor(kf.pose[:3, 2],
                                                                                           dtype=torch.float32)
    expected = 0.5 * z * np.sqrt(26) / (0.5 * (K.fx + K.fy))
    assert torch.allclose(g.scales, expected[:, None].expand(-1, 3), rtol=1e-4)
    points = keyframe_points(kf, 60, 26, m.seed)  # the same draw: colours are the sampled pixels'
    u, v = torch.as_tensor(points.pixels.T)
    assert torch.allclose(g.colors, m._views.view(kf).image[v, u].clamp(0.01, 0.99), atol=1e-5)


def test_pose_update_transforms_gaussians_exactly():
    kf = keyframes()[0]
    m = make_map()
    m.insert(kf)
    g = torch.Generator().manual_seed(0)
    m.params.set_rows("quats", slice(None), torch.randn(m.params["quats"].shape, generator=g))
    before = m.decode(torch.arange(len(m)))
    correction = make_pose(so3_exp(np.array([0.1, -0.3, 0.2])), [1.0, 2.0, -3.0], scale=1.5)
    m.apply_pose_updates(PoseUpdates((0,), kf.pose[None], (correction @ kf.pose)[None]))
    after = m.decode(torch.arange(len(m)))
    A, t = torch.as_tensor(correction[:3, :3]), torch.as_tensor(correction[:3, 3])
    assert torch.allclose(after.means.double(), before.means.double() @ A.T + t, atol=1e-4)
    assert torch.allclose(after.scales, 1.5 * before.scales, rtol=1e-5)
    from kornia.geometry.conversions import quaternion_to_rotation_matrix

    R = (A / 1.5).float()
    assert torch.allclose(quaternion_to_rotation_matrix(after.quats.detach()),
                          R @ quaternion_to_rotation_matrix(before.quats.detach()), atol=1e-5)


def test_bad_depth_inserts_nothing_and_warns():
    kf = keyframes()[0]
    depth = kf.depth.depth.copy()
    depth[0, 0] = np.nan
    m = make_map()
    with pytest.warns(BadDepthWarning):
        m.insert(dataclasses.replace(kf, depth=DepthPrediction(depth)))
    assert len(m) == 0 and m.params.all_finite()


def test_ply_round_trip(tmp_path):
    m = make_map()
    m.insert(keyframes()[0])
    path = tmp_path / "map.ply"
    m.save(str(path))
    saved, loaded = m.decode(torch.arange(len(m))), load_ply(str(path))
    assert len(loaded) == len(saved) > 0
    for field in ("means", "quats", "scales", "opacities", "colors"):
        assert torch.allclose(getattr(loaded, field), getattr(saved, field).detach(), atol=1e-5, rtol=1e-4), field


def test_mapping_reduces_the_photometric_error():
    kfs = keyframes(n=8, step=2)
    renderer = available_renderer()
    m = make_map(iterations=60, loss={"dssim": 0.2})
    for kf in kfs:
        m.insert(kf)
    l1_before, psnr_before = photometric(m, renderer, kfs, m.render_width)
    result = m.optimize(kfs, renderer)
    l1_after, psnr_after = photometric(m, renderer, kfs, m.render_width)
    print(f"\nGaussian map, {len(kfs)} keyframes at 120x36, {len(m)} Gaussians, {result['iterations']} steps: "
          f"L1 {l1_before:.3f} -> {l1_after:.3f}, PSNR {psnr_before:.2f} -> {psnr_after:.2f} dB")
    assert result["rolled_back"] == 0
    assert l1_after < 0.8 * l1_before and psnr_after > psnr_before + 1.5
