import numpy as np
import pytest

from giga import geometry as g


def random_sim3(rng, scale=True):
    xi = rng.normal(size=7)
    xi[3:6] *= 0.5  # |phi| < pi so that log returns the same vector
    if not scale:
        xi[6] = 0.0
    return g.sim3_exp(xi), xi


@pytest.mark.parametrize("seed", range(5))
def test_sim3_exp_log_round_trip(seed):
    rng = np.random.default_rng(seed)
    T, xi = random_sim3(rng)
    assert np.allclose(g.sim3_log(T), xi, atol=1e-8)
    assert np.isclose(g.sim3_scale(T), np.exp(xi[6]))


@pytest.mark.parametrize("seed", range(5))
def test_se3_exp_log_round_trip(seed):
    xi = np.random.default_rng(seed).normal(size=6)
    xi[3:] *= 0.5
    assert np.allclose(g.se3_log(g.se3_exp(xi)), xi, atol=1e-8)


def test_sim3_exp_without_scale_is_se3():
    xi = np.random.default_rng(1).normal(size=7)
    xi[6] = 0.0
    assert np.allclose(g.sim3_exp(xi), g.se3_exp(xi[:6]), atol=1e-10)


def test_small_angle_and_pi_rotations():
    for phi in (np.array([1e-9, 0, 0]), np.array([0, np.pi - 1e-6, 0]), np.array([np.pi, 0, 0])):
        R = g.so3_exp(phi)
        assert np.allclose(g.so3_exp(g.so3_log(R)), R, atol=1e-6)


def test_inverse_and_relative():
    rng = np.random.default_rng(3)
    A, _ = random_sim3(rng)
    B, _ = random_sim3(rng)
    assert np.allclose(g.inverse(A) @ A, np.eye(4), atol=1e-10)
    assert np.allclose(A @ g.relative(A, B), B, atol=1e-10)
    pts = rng.normal(size=(10, 3))
    assert np.allclose(g.transform_points(g.inverse(A), g.transform_points(A, pts)), pts, atol=1e-10)


def test_rotation_angle_and_finiteness():
    R = g.so3_exp(np.radians([0, 30, 0]))
    assert np.isclose(g.rotation_angle_deg(R), 30.0)
    bad = np.eye(4)
    bad[0, 3] = np.nan
    assert not g.is_finite_pose(bad)
    assert g.is_finite_pose(np.eye(4))


def test_pose_validity_and_its_reason():
    R = g.so3_exp(np.array([0.2, -0.4, 1.0]))
    good = g.make_pose(R, [1.0, 2.0, 3.0])
    sheared, reflected, bottom, nan = good.copy(), good.copy(), good.copy(), good.copy()
    sheared[0, :3] += [0.0, 0.01, 0.0]
    reflected[:3, 2] *= -1.0
    bottom[3, 3] = 2.0
    nan[1, 3] = np.nan
    assert g.is_valid_pose(good) and g.pose_problem(good) is None
    assert g.is_valid_pose(np.round(good, 6))  # 6 printed digits (KITTI) are within the tolerance
    assert "not orthonormal" in g.pose_problem(sheared)
    assert "determinant -1" in g.pose_problem(reflected)
    assert "last row" in g.pose_problem(bottom)
    assert "non-finite" in g.pose_problem(nan)
    assert not g.is_valid_pose(g.make_pose(R, [0, 0, 0], scale=2.0))  # a Sim(3) scale is not SE(3)
    assert not g.is_valid_pose(np.eye(3))
    stack = np.stack([good, sheared, reflected, bottom, nan, good * 1e200])
    np.testing.assert_array_equal(g.invalid_poses(stack), [False, True, True, True, True, True])


def test_project_to_se3_gives_the_nearest_rotation():
    R = g.so3_exp(np.array([0.3, 0.1, -0.7]))
    noisy = g.make_pose(R, [1.0, 0.0, 0.0], scale=1e11)
    noisy[:3, :3] += 1e8 * np.random.default_rng(0).normal(size=(3, 3))
    reflected = g.make_pose(R @ np.diag([1.0, 1.0, -1.0]), [0.0, 2.0, 0.0])
    out = g.project_to_se3(np.stack([noisy, reflected]))
    assert not g.invalid_poses(out).any()
    np.testing.assert_allclose(out[0, :3, :3], R, atol=1e-2)
    np.testing.assert_allclose(out[:, :3, 3], [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]])  # translations kept
    np.testing.assert_allclose(g.project_to_se3(g.make_pose(R, [1, 2, 3])), g.make_pose(R, [1, 2, 3]), atol=1e-12)
