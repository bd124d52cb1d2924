import numpy as np
import pytest

from giga import geometry as g
from giga.backend import lie
from giga.backend.pose_graph import Edges, optimize, residuals
from giga.backend.sim3 import Sim3Backend
from giga.testing.contracts import BackendContract, synthetic_frames
from giga.testing.drift import drifting_graph, revisits


@pytest.fixture
def rng():
    return np.random.default_rng(0)


def test_batched_lie_matches_the_single_matrix_helpers(rng):
    xi = rng.normal(size=(20, 7)) * 0.5
    S = lie.exp(xi)
    assert np.allclose(S, np.stack([g.sim3_exp(x) for x in xi]), atol=1e-12)
    assert np.allclose(lie.log(S), xi, atol=1e-9)
    assert np.allclose(lie.inverse(S) @ S, np.eye(4), atol=1e-12)
    x = rng.normal(size=(20, 7)) * 0.1
    conj = S @ lie.exp(x) @ lie.inverse(S)
    assert np.allclose(conj, lie.exp(np.einsum("bij,bj->bi", lie.adjoint(S), x)), atol=1e-10)


@pytest.mark.parametrize(("residual", "atol_b", "atol_H"), [(0.01, 1e-7, 1e-6), (0.2, 2e-3, 1e-2)])
def test_normal_equations_match_finite_difference_jacobians(rng, residual, atol_b, atol_H):
    """H and b assembled from the analytic blocks equal J^T W J and J^T W r of a numerical J, on a
    graph with a fixed node and an edge pointing backwards (its H_ij lands transposed), with small
    residuals and with the large ones a real graph keeps at its optimum (the bounds fail the
    first-order Jr^-1 ~ I + ad / 2 by 10x, and are 10x above the second-order form's error)."""
    from giga.backend.pose_graph import _linearise, _State, _Structure

    poses = lie.exp(rng.normal(size=(4, 7)) * 0.5)
    I, J = np.array([0, 1, 2, 3, 1]), np.array([1, 2, 3, 1, 3])
    measured = (lie.inverse(poses[I]) @ poses[J]) @ lie.exp(rng.normal(size=(5, 7)) * residual)
    edges = Edges(I, J, measured, rng.uniform(0.5, 2.0, size=(5, 7)))
    free_index = np.array([-1, 0, 1, 2])  # node 0 fixed
    structure = _Structure(edges, free_index, 3)
    blocks, b = _linearise(_State.at(poses, edges, lie.inverse(measured)), edges, structure)
    upper = structure.upper(blocks).toarray()
    H = upper + np.triu(upper, 1).T
    r0 = residuals(poses, edges).ravel()
    eps = 1e-6
    Jn = np.zeros((len(r0), 21))
    for k in range(21):
        d = np.zeros((1, 7))
        d[0, k % 7] = eps
        p = poses.copy()
        p[1 + k // 7] = (poses[1 + k // 7][None] @ lie.exp(d))[0]
        Jn[:, k] = (residuals(p, edges).ravel() - r0) / eps
    W = edges.weight.ravel()
    assert np.abs(b - Jn.T @ (W * r0)).max() <= atol_b
    assert np.abs(H - Jn.T @ (W[:, None] * Jn)).max() <= atol_H


def test_consistent_graph_stays_put_and_noisy_one_improves(rng):
    truth = lie.exp(np.cumsum(rng.normal(size=(30, 7)) * [0.5, 0.1, 1, 0.02, 0.05, 0.02, 0.01], axis=0))
    i, j = np.arange(29), np.arange(1, 30)
    loops_i, loops_j = np.array([0, 5]), np.array([29, 20])
    I, J = np.concatenate([i, loops_i]), np.concatenate([j, loops_j])
    measured = lie.inverse(truth[I]) @ truth[J]
    edges = Edges(I, J, measured, np.ones((len(I), 7)))
    same, report = optimize(truth, edges)
    assert np.allclose(same, truth, atol=1e-9) and report.cost_after < 1e-18
    noisy = truth.copy()
    noisy[1:] = truth[1:] @ lie.exp(rng.normal(size=(29, 7)) * 0.05)
    fixed, report = optimize(noisy, edges)
    assert report.cost_after < 1e-10 and np.allclose(fixed, truth, atol=1e-5)


@pytest.mark.slow
def test_kitti00_drift_is_corrected(test_data):
    from giga.eval.trajectory import evaluate_trajectory
    from giga.eval.trajectory_io import read_trajectory

    _, gt = read_trajectory(test_data / "trajectories" / "KITTI_00_gt.txt", "kitti")
    initial, edges = drifting_graph(gt, revisits(gt), yaw_noise_deg=0.02)
    t = np.arange(len(gt)) * 0.1
    before = evaluate_trajectory(initial, gt, t)["ate_rmse_m"]
    optimised, report = optimize(initial, edges)
    after = evaluate_trajectory(optimised, gt, t)["ate_rmse_m"]
    print(f"KITTI 00 drifting odometry: ATE {before:.2f} m -> {after:.2f} m in {report.iterations} iterations")
    assert after <= 0.10 * before
    # converged on its tolerance well before the cap (off Sim(3), the same graph crawled for 30+)
    assert report.iterations <= 8


class TestSim3BackendContract(BackendContract):
    def make(self):
        return Sim3Backend()


def test_backend_closes_a_drifting_loop():
    from giga.geometry import make_pose, so3_exp
    from giga.types import Keyframe, LoopCandidate, TrackResult

    frame = synthetic_frames()[0]
    n = 40
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    truth = [make_pose(so3_exp(np.array([0, -a, 0])), [10 * np.sin(a), 0, 10 * np.cos(a) - 10]) for a in angles]
    backend = Sim3Backend()
    drifted = [truth[0]]
    for k in range(1, n):
        rel = np.linalg.inv(truth[k - 1]) @ truth[k]
        rel[:3, 3] *= 1.02  # 2 % scale drift per step
        drifted.append(drifted[-1] @ rel)
    for k, pose in enumerate(drifted):
        backend.add_keyframe(Keyframe(k, frame, pose, None, TrackResult(pose, True)))
    assert backend.optimize() is None, "nothing to optimise without a loop"
    backend.add_loop(LoopCandidate(query_id=n - 1, match_id=0, score=1.0,
                                   match_T_query=np.linalg.inv(truth[0]) @ truth[n - 1]))
    updates = backend.optimize()
    err_before = np.linalg.norm(drifted[-1][:3, 3] - truth[-1][:3, 3])
    err_after = np.linalg.norm(updates.new_poses[-1][:3, 3] - truth[-1][:3, 3])
    assert err_after < 0.1 * err_before
    assert np.allclose(np.linalg.det(updates.new_poses[:, :3, :3]), 1.0), "poses go back as SE(3)"


def test_projection_onto_sim3_matches_the_svd_polar_factor(rng):
    S = lie.exp(rng.normal(size=(50, 7)) * 0.5)
    bent = S.copy()
    bent[:, :3, :3] += rng.normal(size=(50, 3, 3)) * np.where(np.arange(50) < 40, 1e-3, 0.3)[:, None, None]
    out = lie.project(bent)
    R = out[:, :3, :3] / np.cbrt(lie.det3(out[:, :3, :3]))[:, None, None]
    U, _, Vt = np.linalg.svd(bent[:, :3, :3])
    assert np.allclose(R, U @ Vt, atol=1e-12), "nearly and far off blocks both get the polar factor"
    assert np.allclose(np.swapaxes(R, 1, 2) @ R, np.eye(3), atol=1e-12)
    assert np.allclose(lie.project(S), S, atol=1e-12) and np.array_equal(out[:, :3, 3], bent[:, :3, 3])


def test_bad_backend_settings_name_the_key():
    from giga.errors import ConfigError

    with pytest.raises(ConfigError, match="backend.iterations"):
        Sim3Backend(iterations=0)
    with pytest.raises(ConfigError, match="backend.odometry_sigma"):
        Sim3Backend(odometry_sigma=(0.02, 0.0, 0.002))


def test_far_start_rejects_overshooting_steps_and_still_reaches_the_optimum():
    """0.8 rad / 0.8 m off per pose, Gauss-Newton steps overshoot: the damping must grow on each
    rejection (Nielsen) and LM still land on the exact optimum of a consistent graph."""
    rng = np.random.default_rng(3)
    n = 40
    truth = lie.exp(np.cumsum(rng.normal(size=(n, 7)) * [0.5, 0.1, 1, 0.05, 0.3, 0.05, 0.02], axis=0))
    I, J = np.concatenate([np.arange(n - 1), [0, 10, 5]]), np.concatenate([np.arange(1, n), [n - 1, 30, 35]])
    edges = Edges(I, J, lie.inverse(truth[I]) @ truth[J], np.ones((len(I), 7)))
    start = truth.copy()
    start[1:] = truth[1:] @ lie.exp(rng.normal(size=(n - 1, 7)) * 0.8)
    out, report = optimize(start, edges, iterations=100)
    assert report.rejected > 0, "the start must be far enough for steps to fail"
    assert report.cost_after < 1e-20 and np.allclose(out, truth, atol=1e-9)
