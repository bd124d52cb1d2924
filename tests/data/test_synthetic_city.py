"""The embedded city drive: what the long-run benchmarks and loop-closure tests rely on.

Exact rigid poses that follow the streets (quarter turns, the right lane, waits at red lights),
revisits in both directions, exact depth, places that look the same when revisited, determinism,
and a 20,000-frame drive that costs no more to set up than its route.
"""

from __future__ import annotations

import dataclasses
import inspect
import time

import numpy as np
import pytest

from giga.data.city_layout import DIRECTIONS, LEFT, RIGHT
from giga.data.synthetic_city import SyntheticCity
from giga.data.synthetic_scene import GROUND_Y, LANE, Scene
from giga.errors import DatasetError
from giga.geometry import transform_points
from giga.types import Intrinsics

REVISIT_WITHIN = 1500  # frames of the default drive in which both kinds of revisit happen


@pytest.fixture(scope="module")
def city() -> SyntheticCity:
    return SyntheticCity(width=160, height=48)


def yaw(poses: np.ndarray) -> np.ndarray:
    return np.unwrap(np.arctan2(poses[:, 0, 2], poses[:, 2, 2]))


def backproject(depth: np.ndarray, K: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    z = depth[v, u].astype(np.float64)
    return np.stack([(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z], axis=1)


def project(points: np.ndarray, K: np.ndarray) -> np.ndarray:
    return points[:, :2] / points[:, 2:] * [K[0, 0], K[1, 1]] + K[:2, 2]


def revisits(poses: np.ndarray, gap: int = 50) -> dict[str, tuple[int, int]]:
    """The first (earlier, later) frames more than ``gap`` apart at one place looking the same way
    ("same": within 1 m, 5 deg) and the opposite way ("opposite": within 5 m, 180 +- 5 deg)."""
    xz, heading = poses[:, [0, 2], 3], yaw(poses)
    found: dict[str, tuple[int, int]] = {}
    for j in range(gap + 1, len(poses)):
        near = np.linalg.norm(xz[: j - gap] - xz[j], axis=1)
        turn = np.abs(np.angle(np.exp(1j * (heading[: j - gap] - heading[j]))))
        for kind, hit in (("same", (near < 1.0) & (turn < np.radians(5))),
                          ("opposite", (near < 5.0) & (turn > np.radians(175)))):
            if kind not in found and hit.any():
                found[kind] = (int(np.flatnonzero(hit)[0]), j)
    return found


def test_poses_are_rigid_upright_and_step_m_apart_except_at_stops(city):
    poses = city.gt_poses
    assert len(city) == 3000 and city.name == "synthetic_city" and np.isfinite(poses).all()
    np.testing.assert_array_equal(poses[0], np.eye(4))  # the world frame is the first camera
    R = poses[:, :3, :3]
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.tile(np.eye(3), (len(R), 1, 1)), atol=1e-12)
    np.testing.assert_allclose(R[:, 1], np.tile([0.0, 1.0, 0.0], (len(R), 1)), atol=1e-12)
    assert np.all(poses[:, 1, 3] == 0.0) and np.all(poses[:, 3] == [0, 0, 0, 1])
    steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    moving = np.diff(city.distances) > 0
    assert np.all(np.abs(steps[moving] - 1.0) < 0.05)  # chords of turns, and the weave in the lane
    assert np.all(steps[~moving] == 0.0) and np.all(np.diff(poses, axis=0)[~moving] == 0.0)
    assert len(city.red_light_stops) >= 5
    for frame, length in city.red_light_stops:  # waiting at the light: the pose is held, then it drives on
        assert all(np.array_equal(poses[frame], poses[k]) for k in range(frame + 1, frame + length + 1))
        assert frame + length + 1 >= len(poses) or not np.array_equal(poses[frame], poses[frame + length + 1])


def test_route_turns_left_and_right_by_quarter_turns_on_arcs(city):
    route, heading = city.route, yaw(city.gt_poses)
    quarters = np.diff(route.heading) / (np.pi / 2)
    np.testing.assert_allclose(quarters, np.round(quarters), atol=1e-12)
    assert set(np.round(quarters).tolist()) == {-1.0, 0.0, 1.0}
    assert {LEFT, RIGHT} <= set(route.turns[route.junctions < city.route_length_m].tolist())
    assert np.abs(np.diff(heading)).max() < np.radians(10)  # turned on arcs, not jumped
    k = np.searchsorted(route.s0, route.junctions)  # the turn's piece; the next one leaves the intersection
    done = route.s0[k + 1] < city.route_length_m
    before = np.searchsorted(city.distances, route.junctions[done]) - 1  # the last frames before each turn
    after = np.searchsorted(city.distances, route.s0[k + 1][done])  # and the first after it
    change = np.degrees(heading[after] - heading[before])
    np.testing.assert_allclose(change, 90.0 * route.turns[done], atol=3.0)  # the wobble is below a degree


def test_car_keeps_to_the_right_lane(city):
    poses, grid = city.gt_poses, city.city.grid
    x, z, heading = poses[:, 0, 3], poses[:, 2, 3], yaw(poses)
    q = np.round(heading / (np.pi / 2)).astype(int) % 4
    right = np.array(DIRECTIONS)[(q + 1) % 4]
    centre_x, centre_z = x - LANE / 2 * right[:, 0], z - LANE / 2 * right[:, 1]  # where the centre line would be
    across = np.where(q % 2 == 0, centre_x - grid.x0, centre_z - grid.z0)  # along z: x matters, along x: z
    off_line = np.abs(across - np.round(across / grid.spacing) * grid.spacing)
    straight = np.abs(np.angle(np.exp(1j * (heading - q * np.pi / 2)))) < np.radians(2)
    assert straight.mean() > 0.6 and np.all(off_line[straight] < 0.3)  # the weave, within the lane


def test_streets_are_revisited_in_both_directions(city):
    found = revisits(city.gt_poses[:REVISIT_WITHIN])
    assert set(found) == {"same", "opposite"}, found
    a, b = found["opposite"]
    sideways = (city.gt_poses[b, :3, 3] - city.gt_poses[a, :3, 3]) @ city.gt_poses[a, :3, 0]
    assert abs(sideways) == pytest.approx(LANE, abs=0.5)  # seen from the other lane


def test_depth_lies_on_the_ground_or_a_wall_and_agrees_between_views(city):
    K, bl = city.intrinsics, city.city.buildings
    rng = np.random.default_rng(0)
    for raw in (0, 140, 411, 1374):
        depth = city.frame(raw).gt_depth
        assert np.isfinite(depth).all() and (depth >= 0).all() and (depth[24:] > 0).all()  # sky only above
        v, u = np.nonzero(depth > 0)
        pick = rng.choice(len(u), 200, replace=False)
        world = transform_points(city.gt_poses[raw], backproject(depth, K.K, u[pick], v[pick]))
        x, y, zw = world.T[:, :, None]
        eps = 1e-4
        inside = (x > bl.x0 - eps) & (x < bl.x1 + eps) & (zw > bl.z0 - eps) & (zw < bl.z1 + eps)
        inside &= y > GROUND_Y - bl.height - eps
        on_wall = np.minimum.reduce([np.abs(x - bl.x0), np.abs(x - bl.x1), np.abs(zw - bl.z0),
                                     np.abs(zw - bl.z1)]) < eps
        assert np.all((np.abs(world[:, 1] - GROUND_Y) < eps) | (inside & on_wall).any(axis=1))
        # the same points seen from three frames on, along exactly the rays through their projections
        pose = city.gt_poses[raw + 3]
        cam = transform_points(np.linalg.inv(pose), world)
        uv = project(cam, K.K)
        seen = (cam[:, 2] > 0.1) & np.all((uv > 0) & (uv < [K.width - 1, K.height - 1]), axis=1)
        cast = np.array([city.city.render(pose, Intrinsics(K.fx, K.fy, K.cx - p[0], K.cy - p[1], 1, 1),
                                          colour=False)[1][0, 0] for p in uv[seen]])
        assert seen.sum() > 50 and np.all(cast <= cam[seen, 2] * (1 + 1e-5) + 1e-4)
        assert np.mean(np.abs(cast - cam[seen, 2]) <= cam[seen, 2] * 1e-5 + 1e-4) > 0.8


def test_culling_and_the_two_pass_cast_change_nothing(city):
    """The city casts only against boxes in view, near ones first: exactly what casting every box gives."""
    everything = Scene(city.city.grid, city.city.buildings, city.city.noise)
    for raw in (0, 140, 700, 1165):  # along a street, at a stop line, in a turn, the other way
        fast, plain = city.city.render(city.gt_poses[raw], city.intrinsics), everything.render(
            city.gt_poses[raw], city.intrinsics)
        np.testing.assert_array_equal(fast[1], plain[1])
        np.testing.assert_array_equal(fast[0], plain[0])


def test_a_place_revisited_looks_the_same_and_other_places_differ():
    city = SyntheticCity(n_frames=REVISIT_WITHIN)
    first, again = revisits(city.gt_poses)["same"]
    K = city.intrinsics
    (image_a, depth_a), (image_b, _) = [(f.image.mean(axis=2), f.gt_depth) for f in map(city.frame, (first, again))]
    elsewhere = city.frame(first + 200).image.mean(axis=2)
    # facade patches of the first visit, and where the second visit sees them
    v, u = np.mgrid[8:136:16, 8:472:16].reshape(2, -1)
    world = transform_points(city.gt_poses[first], backproject(depth_a, K.K, u, v))
    wall = (depth_a[v, u] > 3) & (depth_a[v, u] < 40) & (world[:, 1] < GROUND_Y - 1.0)
    uv = np.round(project(transform_points(np.linalg.inv(city.gt_poses[again]), world[wall]), K.K)).astype(int)
    inside = np.all((uv >= 7) & (uv < [K.width - 7, K.height - 7]), axis=1)
    assert inside.sum() >= 10

    def ncc(a: np.ndarray, b: np.ndarray) -> float:
        a, b = a - a.mean(), b - b.mean()
        return float((a * b).sum() / np.sqrt((a * a).sum() * (b * b).sum() + 1e-9))

    def patch(image, x, y):
        return image[y - 7:y + 8, x - 7:x + 8]

    pairs = list(zip(u[wall][inside], v[wall][inside], uv[inside], strict=True))
    same = [ncc(patch(image_a, x, y), patch(image_b, *p)) for x, y, p in pairs]
    other = [ncc(patch(image_a, x, y), patch(elsewhere, *p)) for x, y, p in pairs]
    assert np.median(same) > 0.8 and np.median(other) < 0.3


def test_same_seed_same_bytes_other_seed_other_city():
    make = lambda seed, n=300: SyntheticCity(n_frames=n, width=96, height=32, seed=seed)  # noqa: E731
    a, b, c = make(0), make(0), make(1)
    fa, fb, fc = a.frame(250), b.frame(250), c.frame(7)
    assert fa.image.tobytes() == fb.image.tobytes() and fa.gt_depth.tobytes() == fb.gt_depth.tobytes()
    np.testing.assert_array_equal(a.gt_poses, b.gt_poses)
    assert not np.array_equal(a.city.buildings.x0[:50], c.city.buildings.x0[:50])
    assert np.abs(a.frame(7).image.astype(int) - fc.image.astype(int)).mean() > 10
    long = make(0, 3000)  # a longer drive of a seed starts as the shorter one
    np.testing.assert_array_equal(long.gt_poses[:300], a.gt_poses)
    assert not np.allclose(long.gt_poses[-1], make(1, 3000).gt_poses[-1])


def test_a_20000_frame_drive_sets_up_and_renders_its_last_frame_quickly():
    t0 = time.perf_counter()
    drive = SyntheticCity(n_frames=20000, width=160, height=48)
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    last = drive.frame(19999)
    render = time.perf_counter() - t0
    print(f"20000-frame city: set up in {setup:.2f} s, frame 19999 (160x48) in {1e3 * render:.1f} ms, "
          f"{drive.route_length_m / 1000:.1f} km")
    assert setup < 3.0 and render < 0.5
    assert drive.route_length_m > 15000 and np.isfinite(drive.gt_poses).all()
    assert last.image.shape == (48, 160, 3) and (last.gt_depth[24:] > 0).all()


def test_config_holds_every_constructor_argument_with_its_default():
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    from giga.testing.configs import composed

    config = OmegaConf.to_container(composed("data=synthetic_city").data, resolve=False)
    params = inspect.signature(SyntheticCity.__init__).parameters
    assert config.pop("_target_") == "giga.data.synthetic_city.SyntheticCity"
    defaults = {name: p.default for name, p in params.items() if name != "self"}
    assert config == {**defaults, "grid": dataclasses.asdict(defaults["grid"])}
    made = instantiate({"_target_": "giga.data.synthetic_city.SyntheticCity", **config, "n_frames": 80,
                        "stops": [[5, 3]], "speeds": [[40, 0.5]]})
    assert len(made) == 80 and np.array_equal(made.gt_poses[5], made.gt_poses[8])


@pytest.mark.parametrize(("kwargs", "key"), [
    (dict(n_frames=1), "data.n_frames"), (dict(width=8), "data.width"), (dict(step_m=0.0), "data.step_m"),
    (dict(grid=dict(blocks_x=0)), "data.grid.blocks_x"), (dict(grid=dict(blocks_z=-2)), "data.grid.blocks_z"),
    (dict(grid=dict(street_spacing=20.0)), "data.grid.street_spacing"),
    (dict(building_height=-1.0), "data.building_height"),
    (dict(red_lights=1.5), "data.red_lights"), (dict(red_light_frames=-1), "data.red_light_frames"),
    (dict(stops=[3]), "data.stops"), (dict(speeds=[[3, 0]]), "data.speeds"), (dict(stride=0), "data.stride"),
])
def test_bad_config_raises_naming_the_key(kwargs, key):
    with pytest.raises(DatasetError, match=key):
        SyntheticCity(**{"n_frames": 50, **kwargs})
