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


def test_analytic_jacobians_match_finite_differences_near_the_optimum(rng):
    from giga.backend.pose_graph import _linearise, _Structure

    poses = lie.exp(rng.normal(size=(2, 7)) * 0.5)
    measured = (lie.inverse(poses[:1]) @ poses[1:]) @ lie.exp(rng.normal(size=(1, 7)) * 0.01)
    edges = Edges(np.array([0]), np.array([1]), measured, np.ones((1, 7)))
    structure = _Structure(edges, np.array([0, 1]), 2)
    blocks, b = _linearise(poses, edges, structure)
    r0 = residuals(poses, edges)[0]
    eps = 1e-6
    J = np.zeros((7, 14))
    for k in range(14):
        d = np.zeros((1, 7))
        d[0, k % 7] = eps
        p = poses.copy()
        p[k // 7] = (poses[k // 7][None] @ lie.exp(d))[0]
        J[:, k] = (residuals(p, edges)[0] - r0) / eps
    assert np.allclose(b, J.T @ r0, atol=1e-4)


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
    optimised, _ = optimize(initial, edges)
    after = evaluate_trajectory(optimised, gt, t)["ate_rmse_m"]
    print(f"KITTI 00 drifting odometry: ATE {before:.2f} m -> {after:.2f} m")
    assert after <= 0.10 * before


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
