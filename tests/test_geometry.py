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
