"""The embedded synthetic street: deterministic, exact ground truth, and trackable by classic features.

The tracking, mapping and loop-closure tests build on this sequence, so these tests pin what they
rely on: depth, poses and intrinsics agree exactly, the route closes, and ORB tracks it.
"""

from __future__ import annotations

import inspect
import time

import cv2
import numpy as np
import pytest

from giga.data.synthetic import SyntheticStreet
from giga.data.synthetic_scene import GROUND_Y
from giga.errors import DatasetError
from giga.geometry import relative, so3_log, transform_points
from giga.types import Intrinsics


@pytest.fixture(scope="module")
def street() -> SyntheticStreet:
    return SyntheticStreet()


@pytest.fixture(scope="module")
def frames(street):
    return {i: street.frame(i) for i in (0, 3)}


def angle_deg(R: np.ndarray) -> float:
    return float(np.degrees(np.linalg.norm(so3_log(R))))


def backproject(depth: np.ndarray, K: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """[N, 3] camera points of pixels (u, v) with their z-depths."""
    z = depth[v, u].astype(np.float64)
    return np.stack([(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z], axis=1)


def project(points: np.ndarray, K: np.ndarray) -> np.ndarray:
    return points[:, :2] / points[:, 2:] * [K[0, 0], K[1, 1]] + K[:2, 2]


def test_same_seed_same_bytes_other_seed_differs():
    make = lambda seed: SyntheticStreet(n_frames=20, width=96, height=32, seed=seed)  # noqa: E731
    a, b, c = make(0).frame(7), make(0).frame(7), make(1).frame(7)
    assert a.image.tobytes() == b.image.tobytes() and a.gt_depth.tobytes() == b.gt_depth.tobytes()
    np.testing.assert_array_equal(a.gt_pose, b.gt_pose)
    assert np.abs(a.image.astype(int) - c.image.astype(int)).mean() > 10


def test_a_sequence_name_picks_its_street():
    """So a sweep over data.sequence (the KITTI tables' experiments, in small) runs on the street."""
    a = SyntheticStreet(n_frames=20, width=96, height=32, sequence="07").frame(5)
    b = SyntheticStreet(n_frames=20, width=96, height=32, seed=7).frame(5)
    c = SyntheticStreet(n_frames=20, width=96, height=32, sequence="2013_05_28_drive_0007_sync").frame(5)
    assert a.image.tobytes() == b.image.tobytes() == c.image.tobytes()
    # a name without a number (4Seasons' environments) picks one street of its own, the same every time
    office, again, town = (SyntheticStreet(n_frames=20, width=96, height=32, sequence=name).frame(5)
                           for name in ("office_loop", "office_loop", "old_town"))
    assert office.image.tobytes() == again.image.tobytes() != town.image.tobytes()


def test_shapes_dtypes_intrinsics_and_timestamps(street, frames):
    f = frames[0]
    assert len(street) == 150 and street.name == "synthetic"
    assert f.image.shape == (144, 480, 3) and f.image.dtype == np.uint8
    assert f.gt_depth.shape == (144, 480) and f.gt_depth.dtype == np.float32
    assert f.gt_pose.dtype == np.float64
    np.testing.assert_array_equal(f.gt_pose, np.eye(4))  # the world frame is the first camera
    K = street.intrinsics
    assert (K.fx, K.fy, K.cx, K.cy, K.width, K.height) == (288.0, 288.0, 239.5, 71.5, 480, 144)
    np.testing.assert_allclose(street.timestamps, np.arange(150) / 10.0)
    assert f.source == "synthetic#0" and street.index.images[5] == "synthetic#5"
    assert street.describe()["has_gt_depth"] and street.has_gt_poses


def test_selection_picks_raw_frames():
    full = SyntheticStreet(n_frames=40, width=64, height=32)
    part = SyntheticStreet(n_frames=40, width=64, height=32, start=10, end=40, stride=3)
    assert len(part) == 10
    f = part.frame(1)
    assert f.source == "synthetic#13" and f.timestamp == pytest.approx(1.3)
    np.testing.assert_array_equal(f.gt_pose, full.gt_poses[13])
    np.testing.assert_array_equal(f.gt_depth, full.frame(13).gt_depth)


@pytest.mark.parametrize("kwargs", [dict(n_frames=1), dict(step_m=0.0), dict(width=8), dict(stride=0)])
def test_bad_arguments_raise(kwargs):
    with pytest.raises(DatasetError):
        SyntheticStreet(**kwargs)


def test_route_drives_smoothly_around_the_block_and_revisits_the_start(street):
    poses = street.gt_poses
    assert street.loop_frame == 140 and street.route_length_m == pytest.approx(140.0)
    R = poses[:, :3, :3]
    np.testing.assert_allclose(R[:, 1], np.tile([0.0, 1.0, 0.0], (150, 1)), atol=1e-12)  # upright
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.tile(np.eye(3), (150, 1, 1)), atol=1e-12)
    assert np.all(poses[:, 1, 3] == 0.0)  # the camera stays 1.65 m above the road
    steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    assert np.all(np.abs(steps - 1.0) < 0.1)
    yaw = np.unwrap(np.arctan2(R[:, 0, 2], R[:, 2, 2]))
    assert np.abs(np.diff(yaw)).max() < np.radians(8)  # corners are turned, not jumped
    assert yaw[140] - yaw[0] == pytest.approx(2 * np.pi, abs=0.01)  # one full lap of right turns
    for k in range(140, 150):  # the revisit: near the first lap's pose, looking the same way
        rel = relative(poses[k - 140], poses[k])
        assert np.linalg.norm(rel[:3, 3]) < 1.0 and angle_deg(rel[:3, :3]) < 2.0


def test_short_sequences_drive_part_of_a_full_size_block():
    short = SyntheticStreet(n_frames=20, width=64, height=32)
    assert short.loop_frame is None and short.route_length_m == pytest.approx(100.0)


def test_depth_is_finite_with_zero_only_for_sky(street, frames):
    image, depth = street.render(125)  # a corner with open sky
    for d in (depth, frames[0].gt_depth, frames[3].gt_depth):
        assert np.isfinite(d).all() and (d >= 0).all()
        assert (d[72:] > 0).all()  # below the horizon every ray meets the road or a wall
    sky = depth == 0
    assert sky.sum() > 500
    colour = image[sky].mean(axis=0)
    assert colour[2] > colour[0] + 20  # blue
    assert not np.isnan(image).any()


def test_depth_poses_and_intrinsics_agree_exactly(street, frames):
    """A pixel of frame 0 back-projected with its depth lies on the surface frame 3 sees along
    the ray through its projection (checked by casting exactly that ray), unless occluded."""
    K, f0 = street.intrinsics, frames[0]
    rng = np.random.default_rng(0)
    v, u = np.nonzero(f0.gt_depth > 0)
    pick = rng.choice(len(u), 300, replace=False)
    u, v = u[pick], v[pick]
    world = transform_points(f0.gt_pose, backproject(f0.gt_depth, K.K, u, v))
    pose3 = street.gt_poses[3]
    cam3 = transform_points(np.linalg.inv(pose3), world)
    uv3 = project(cam3, K.K)
    seen = (cam3[:, 2] > 0.1) & np.all((uv3 > 0) & (uv3 < [K.width - 1, K.height - 1]), axis=1)
    assert seen.sum() > 150
    cast = np.array([  # a one-pixel camera whose only pixel centre is (u3, v3)
        street.street.render(pose3, Intrinsics(K.fx, K.fy, K.cx - p[0], K.cy - p[1], 1, 1), colour=False)[1][0, 0]
        for p in uv3[seen]])
    z = cam3[seen, 2]
    assert np.all(cast <= z * (1 + 1e-5) + 1e-4)  # nothing seen behind a surface point
    assert np.mean(np.abs(cast - z) <= z * 1e-5 + 1e-4) > 0.9  # the same point, where not occluded
    # and every such point lies on the road or on a wall of a building
    b, (x, y, zw) = street.street.buildings, world.T[:, :, None]
    eps = 1e-4
    inside = (x > b.x0 - eps) & (x < b.x1 + eps) & (zw > b.z0 - eps) & (zw < b.z1 + eps)
    inside &= y > GROUND_Y - b.height - eps
    on_wall = np.minimum.reduce([np.abs(x - b.x0), np.abs(x - b.x1), np.abs(zw - b.z0), np.abs(zw - b.z1)]) < eps
    assert np.all((np.abs(world[:, 1] - GROUND_Y) < eps) | (inside & on_wall).any(axis=1))


def test_colours_agree_between_views(street, frames):
    K, f0, f3 = street.intrinsics.K, frames[0], frames[3]
    v, u = np.mgrid[0:144, 0:480]
    cam3 = transform_points(relative(f3.gt_pose, f0.gt_pose), backproject(f0.gt_depth, K, u.ravel(), v.ravel()))
    uv = np.where(f0.gt_depth.reshape(-1, 1) > 0, project(cam3, K), -10.0).astype(np.float32).reshape(144, 480, 2)
    depth3 = cv2.remap(f3.gt_depth, uv, None, cv2.INTER_NEAREST, borderValue=-1)
    z = cam3[:, 2].reshape(144, 480)
    visible = (f0.gt_depth > 0) & (np.abs(depth3 - z) < 0.01 * z)  # in view and not occluded
    grey = lambda img: cv2.cvtColor(img, cv2.COLOR_RGB2GRAY).astype(np.float32)  # noqa: E731
    diff = np.abs(cv2.remap(grey(f3.image), uv, None, cv2.INTER_LINEAR) - grey(f0.image))[visible]
    assert visible.mean() > 0.3
    assert np.median(diff) < 5.0


def test_render_time_per_frame():
    fresh = SyntheticStreet()
    times = []
    for raw in range(20, 25):
        t0 = time.perf_counter()
        fresh.frame(raw)
        times.append(time.perf_counter() - t0)
    print(f"synthetic frame 480x144 (colour + depth): {1000 * np.median(times):.1f} ms median")
    assert max(times) < 0.5


def test_image_and_depth_come_from_one_render(street, monkeypatch):
    calls = []
    original = street.street.render
    monkeypatch.setattr(street.street, "render", lambda *a, **k: calls.append(1) or original(*a, **k))
    street.frame(9)
    n = len(calls)
    street._load_depth(9), street._load_image(9)
    assert n > 0 and len(calls) == n


def orb(image):
    return cv2.ORB_create(1000).detectAndCompute(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY), None)


def ratio_matches(a, b):
    (ka, da), (kb, db) = a, b
    pairs = cv2.BFMatcher(cv2.NORM_HAMMING).knnMatch(da, db, k=2)
    good = [m for m, n in pairs if m.distance < 0.8 * n.distance]
    return np.float64([ka[m.queryIdx].pt for m in good]), np.float64([kb[m.trainIdx].pt for m in good])


def test_orb_recovers_the_relative_rotation(street, frames):
    f0, f3 = frames[0], frames[3]
    features = orb(f0.image), orb(f3.image)
    assert min(len(features[0][0]), len(features[1][0])) > 300
    p0, p3 = ratio_matches(*features)
    K = street.intrinsics.K
    E, mask = cv2.findEssentialMat(p0, p3, K, cv2.RANSAC, 0.999, 1.0)
    _, R, t, _ = cv2.recoverPose(E[:3], p0, p3, K, mask=mask)
    truth = relative(f3.gt_pose, f0.gt_pose)  # cam3_T_cam0, what recoverPose estimates
    assert angle_deg(R @ truth[:3, :3].T) < 1.0
    direction = truth[:3, 3] / np.linalg.norm(truth[:3, 3])
    assert np.degrees(np.arccos(np.clip(float(t.ravel() @ direction), -1, 1))) < 10.0


def test_places_differ_and_the_revisit_looks_the_same(street, frames):
    """What a bag-of-words loop detector needs: the revisit matches the start, other places do not."""
    start = orb(frames[0].image)

    def inliers(raw):
        p, q = ratio_matches(start, orb(street.render(raw)[0]))
        _, mask = cv2.findFundamentalMat(p, q, cv2.FM_RANSAC, 1.0, 0.999)
        return 0 if mask is None else int(mask.sum())

    revisit = inliers(street.loop_frame)
    assert revisit > 200
    assert max(inliers(raw) for raw in (35, 70, 105)) < revisit / 5


def test_config_holds_every_constructor_argument_with_its_default():
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    from giga.testing.configs import composed

    config = OmegaConf.to_container(composed("data=synthetic").data, resolve=False)
    params = inspect.signature(SyntheticStreet.__init__).parameters
    assert config.pop("_target_") == "giga.data.synthetic.SyntheticStreet"
    assert config == {name: p.default for name, p in params.items() if name != "self"}
    assert len(instantiate({"_target_": "giga.data.synthetic.SyntheticStreet", **config, "n_frames": 5})) == 5


def test_stops_and_speed_changes_follow_the_distance_driven():
    plain = SyntheticStreet(n_frames=150)
    traffic = SyntheticStreet(n_frames=150, stops=[[30, 10]], speeds=[[60, 0.5], [80, 1.0]])
    poses = traffic.index.gt_poses
    assert all(np.array_equal(poses[30], poses[i]) for i in range(31, 40))  # waiting
    steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    assert steps[65] == pytest.approx(0.5, rel=0.05) and steps[85] == pytest.approx(1.0, rel=0.05)
    assert traffic.loop_frame == plain.loop_frame  # the block is sized so that the lap still closes there
    np.testing.assert_allclose(poses[traffic.loop_frame][:3, 3], poses[0][:3, 3], atol=0.5)
    with pytest.raises(DatasetError, match="data.stops"):
        SyntheticStreet(n_frames=50, stops=[3])
