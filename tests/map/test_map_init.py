"""How the hash LoD map starts new anchors and what it renders: pixel patches, sky points, pruning,
coverage, and the long synthetic street its level-of-detail experiment needs."""

from __future__ import annotations

import dataclasses

import numpy as np
import torch
from test_hash_lod import (  # noqa: F401 (one_torch_thread: autouse)
    available_renderer,
    keyframes,
    one_torch_thread,
    photometric,
    with_additions,
)

from giga.map.expansion import keyframe_points
from giga.map.fitting import torch_threads
from giga.map.hash_lod.map import HashLoDMap
from giga.map.hash_lod.patches import patch_grid, pixel_patches
from giga.renderer.inputs import ALPHA_MIN
from giga.testing.contracts import keyframes_from
from giga.types import Camera, DepthPrediction, Gaussians, Intrinsics


def test_patch_grid_starts_at_the_centre_and_takes_the_nearest_cells():
    cells = patch_grid(24)
    assert cells.shape == (24, 2) and cells[0].tolist() == [0, 0]
    assert len({tuple(c) for c in cells}) == 24 and np.abs(cells).max() == 2  # 5 x 5 without a corner
    radii = (cells ** 2).sum(axis=1)
    assert (np.diff(radii) >= 0).all()


def test_patches_do_not_cross_depth_edges():
    K = Intrinsics(10.0, 10.0, 4.5, 4.5, 10, 10)
    depth = np.full((10, 10), 5.0, np.float32)
    depth[:, 6:] = 50.0  # a far wall right of column 5
    image = np.random.default_rng(0).uniform(size=(10, 10, 3))
    world, colors = pixel_patches(np.array([[5, 5]]), np.array([5.0]), depth, image, K, np.eye(4), 9, np.array([1.0]))
    assert np.allclose(world[0, :, 2], 5.0)  # the cells at column 6 fell back on the centre
    assert np.allclose(colors[0, 0], image[5, 5]) and np.allclose(colors[0, 1], image[4, 5])


def test_a_new_anchor_draws_its_pixels_before_any_step():
    kfs = keyframes(n=2, step=1)[:1]
    psnr = {}
    for name, settings in (("paper", {}), ("giga", with_additions())):
        m = HashLoDMap(device="cpu", **settings)
        m.insert(kfs[0])
        psnr[name] = photometric(m, available_renderer(), kfs, m.render_width)[1]
    # the reference's start: faint anchors with k Gaussians on their centres, in the MLP's colour
    assert psnr["giga"] > 17.0 and psnr["paper"] < psnr["giga"] - 3.0, psnr


def test_sky_becomes_far_points_only_in_dense_depth():
    kf = keyframes()[0]
    depth = kf.depth.depth.copy()
    depth[:8] = 0.0  # sky over the top rows, as the synthetic street marks it
    kf = dataclasses.replace(kf, depth=DepthPrediction(depth))
    far = keyframe_points(kf, 120, 4, 0, sky_distance=1000.0)
    assert np.isclose(far.depth.max(), 1000.0) and len(far.depth) > len(keyframe_points(kf, 120, 4, 0).depth)
    sparse = np.where(np.random.default_rng(0).uniform(size=depth.shape) < 0.2, depth, 0.0)  # LiDAR-like
    lidar = keyframe_points(dataclasses.replace(kf, depth=DepthPrediction(sparse)), 120, 4, 0, sky_distance=1000.0)
    assert lidar.depth.max() < 1000.0


def test_gaussians_below_the_alpha_floor_change_no_pixel():
    g = torch.Generator().manual_seed(0)
    n = 200
    means = torch.cat([torch.rand(n, 2, generator=g) * 4 - 2, 4 + torch.rand(n, 1, generator=g)], dim=1)
    opacity = torch.rand(n, generator=g)
    opacity[::3] = ALPHA_MIN * 0.999  # what decode drops
    full = Gaussians(means, torch.nn.functional.normalize(torch.randn(n, 4, generator=g), dim=1),
                     0.05 + 0.2 * torch.rand(n, 3, generator=g), opacity, torch.rand(n, 3, generator=g))
    keep = opacity >= ALPHA_MIN
    kept = Gaussians(*(getattr(full, f)[keep] for f in ("means", "quats", "scales", "opacities", "colors")))
    camera = Camera(np.eye(4), Intrinsics(40.0, 40.0, 23.5, 15.5, 48, 32))
    a, b = (available_renderer().render(x, camera) for x in (full, kept))
    assert torch.equal(a.color, b.color) and torch.equal(a.alpha, b.alpha)


def test_coverage_alpha_adds_only_what_the_map_does_not_draw():
    kfs = keyframes(n=4, step=1)[:2]
    renderer = available_renderer()
    counts = []
    for coverage in (0.0, 0.5):
        m = HashLoDMap(device="cpu", iterations=1, **with_additions(coverage_alpha=coverage))
        m.insert(kfs[0])
        m.optimize(kfs[:1], renderer)
        before = m.stats()["n_anchors"]
        m.insert(kfs[1])
        counts.append(m.stats()["n_anchors"] - before)
    assert 0 < counts[1] < 0.5 * counts[0], counts


def test_torch_threads_is_restored():
    before = torch.get_num_threads()
    with torch_threads(1):
        assert torch.get_num_threads() == 1
    with torch_threads(None):
        assert torch.get_num_threads() == before
    assert torch.get_num_threads() == before


def test_the_long_street_reaches_the_coarsest_level():
    from giga.data.synthetic import SyntheticStreet

    data = SyntheticStreet(n_frames=40, width=240, height=72, step_m=4.0, building_height=0.35, hills_distance=400.0,
                           end=2)
    frames = tuple(data)
    assert max(float(f.gt_depth.max()) for f in frames) > 160.0  # hills beyond the last band
    # no sky points: level 4 holds only the hills
    m = HashLoDMap(device="cpu", insertion={"pixel_subsample": 1, "sky_distance": 0.0})
    for kf in keyframes_from(frames):
        m.insert(kf)
    per_level = m.stats()["n_anchors_per_level"]
    assert per_level[0] > 0 and per_level[4] > 0, per_level


def test_landmark_depth_is_exact_on_a_plane_and_unknown_outside():
    from giga.map.expansion import interpolate_depth

    K = Intrinsics(50.0, 50.0, 31.5, 23.5, 64, 48)
    rng = np.random.default_rng(0)
    pixels = np.concatenate([rng.uniform(10, 40, (30, 2)), [[10, 10], [40, 10], [10, 40], [40, 40]]])
    x, y = (pixels[:, 0] - K.cx) / K.fx, (pixels[:, 1] - K.cy) / K.fy
    z = 10.0 / (1.0 + 0.5 * x + 0.2 * y)  # the plane 0.05 X + 0.02 Y + 0.1 Z = 1
    depth = interpolate_depth(pixels, z, K.width, K.height)
    v, u = np.mgrid[12:38, 12:38]
    expected = 10.0 / (1.0 + 0.5 * (u - K.cx) / K.fx + 0.2 * (v - K.cy) / K.fy)
    assert np.allclose(depth[12:38, 12:38], expected, rtol=1e-5)
    assert depth[0, 0] == 0 and depth[47, 63] == 0


def test_levels_keep_the_frustum_small_down_a_long_street():
    """The LoD ablation in small (``+experiment=ablation_lod`` is the full one, 11x): one level keeps every far
    point of every keyframe at 0.1 m and draws them all; five draw far points from coarse, shared voxels."""
    from giga.data.synthetic import SyntheticStreet
    from giga.types import Camera

    data = SyntheticStreet(n_frames=60, width=240, height=72, step_m=4.0, building_height=0.35, hills_distance=400.0,
                           block_aspect=40.0)
    kfs = keyframes_from(tuple(data))
    frustum = {}
    for levels in (1, 5):
        m = HashLoDMap(lod={"levels": levels}, render_width=160, insertion={"sky_distance": 1000.0}, device="cpu")
        for kf in kfs:
            m.insert(kf)
        frustum[levels] = np.mean([len(m.select(Camera(kf.pose, kf.frame.intrinsics))) for kf in kfs])
    assert frustum[5] < frustum[1] / 3, frustum  # measured 1868 vs 6693
