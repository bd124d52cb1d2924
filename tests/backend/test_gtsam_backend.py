"""backend=gtsam: gtsam's conventions as giga reads them, agreement with backend=sim3 on a real
trajectory's graph, and the fallback when gtsam is missing."""

import importlib.util
import sys

import numpy as np
import pytest

from giga.backend import gtsam_graph, lie
from giga.backend.gtsam_backend import GtsamBackend
from giga.backend.pose_graph import Edges, cost
from giga.backend.sim3 import Sim3Backend
from giga.errors import ComponentUnavailable
from giga.testing.configs import composed
from giga.testing.contracts import synthetic_frames
from giga.testing.drift import drifting_graph, revisits
from giga.types import Keyframe, LoopCandidate, TrackResult

needs_gtsam = pytest.mark.skipif(importlib.util.find_spec("gtsam") is None,
                                 reason="gtsam is not installed: pip install 'giga-slam[gtsam]'")
def backend_config(option: str):
    """The backend node of ``giga backend=<option>``, composed as a run composes it."""
    return composed(f"backend={option}").backend


@pytest.fixture
def rng():
    return np.random.default_rng(0)


@needs_gtsam
def test_similarity3_matrices_and_tangents_map_onto_giga_s(rng):
    import gtsam

    xi = rng.normal(size=(10, 7)) * 0.5  # giga order (rho, phi, sigma)
    S = lie.exp(xi)
    for k in range(10):
        value = gtsam_graph.to_similarity3(S[k])
        assert np.allclose(gtsam_graph.from_similarity3(value), S[k], atol=1e-12)
        assert np.isclose(value.scale(), np.exp(xi[k, 6]))
        tangent = gtsam.Similarity3.Logmap(value)  # gtsam order (omega, u, lambda)
        assert np.allclose(tangent, xi[k, gtsam_graph.TO_GTSAM], atol=1e-9)


@needs_gtsam
def test_gtsam_error_is_half_giga_s_cost_with_unequal_sigmas(rng):
    """Every residual component weighted differently: a wrong sigma order changes the error."""
    poses = lie.exp(rng.normal(size=(5, 7)) * 0.3)
    I, J = np.array([0, 1, 2, 3, 0]), np.array([1, 2, 3, 4, 4])
    measured = lie.inverse(poses[I]) @ poses[J] @ lie.exp(rng.normal(size=(5, 7)) * 0.05)
    edges = Edges(I, J, measured, rng.uniform(1.0, 1e4, size=(5, 7)))
    graph, values = gtsam_graph.build_graph(poses, edges)
    assert np.isclose(2.0 * graph.error(values), cost(poses, edges), rtol=1e-9)


def _kitti00_keyframes(test_data, every: int = 5) -> tuple[np.ndarray, list[tuple[int, int, np.ndarray]]]:
    """(drifting keyframe poses, loops (match, query, match_T_query)) on KITTI 00's ground truth
    with every ``every``-th pose a keyframe: a real trajectory with its loops. The poses keep the
    drifted Sim(3) scale, so the backends' odometry edges are the helper's drifting odometry."""
    from giga.eval.trajectory_io import read_trajectory

    _, gt = read_trajectory(test_data / "trajectories" / "KITTI_00_gt.txt", "kitti")
    keyframes = gt[::every]
    pairs = revisits(keyframes, min_gap=200 // every, every=2)
    initial, _ = drifting_graph(keyframes, pairs)
    return initial, [(a, b, np.linalg.inv(keyframes[a]) @ keyframes[b]) for a, b in pairs]


def _solve_through(backend, poses: np.ndarray, loops) -> np.ndarray:
    frame = synthetic_frames()[0]
    for k, pose in enumerate(poses):
        backend.add_keyframe(Keyframe(k, frame, pose, None, TrackResult(pose, True)))
    for match, query, measured in loops:
        backend.add_loop(LoopCandidate(query_id=query, match_id=match, score=1.0, match_T_query=measured))
    return backend.optimize().new_poses


@needs_gtsam
@pytest.mark.slow
def test_sim3_and_gtsam_agree_within_a_centimetre_on_kitti00(test_data):
    poses, loops = _kitti00_keyframes(test_data)
    assert len(loops) >= 10, "the graph must carry KITTI 00's loops"
    settings = {"iterations": 200, "tolerance": 1e-12}
    ours = _solve_through(Sim3Backend(**settings), poses, loops)
    theirs = _solve_through(GtsamBackend(**settings), poses, loops)
    moved = np.linalg.norm(ours[:, :3, 3] - poses[:, :3, 3], axis=1).max()
    assert moved > 5.0, "the loops must move the drifting poses for the agreement to mean anything"
    gap = np.linalg.norm(ours[:, :3, 3] - theirs[:, :3, 3], axis=1)
    print(f"sim3 vs gtsam on {len(poses)} KITTI 00 keyframes, {len(loops)} loops: poses moved up to "
          f"{moved:.1f} m, max per-pose gap {gap.max() * 1000:.2f} mm")
    assert gap.max() <= 0.01
    assert np.allclose(np.linalg.det(theirs[:, :3, :3]), 1.0), "gtsam's poses go back as SE(3) too"


def test_missing_gtsam_raises_component_unavailable_with_the_install_hint(monkeypatch):
    monkeypatch.setitem(sys.modules, "gtsam", None)  # what `import gtsam` meets without the package
    with pytest.raises(ComponentUnavailable) as info:
        GtsamBackend()
    assert "pip install 'giga-slam[gtsam]'" in info.value.reason
    assert info.value.fallbacks == ("sim3",)


def test_backend_config_falls_back_to_sim3_without_gtsam(monkeypatch):
    from giga.build import _build_group

    monkeypatch.setitem(sys.modules, "gtsam", None)
    component, fallback = _build_group("backend", backend_config("gtsam"), "gtsam",
                                       lambda group, option: backend_config(option), {})
    assert isinstance(component, Sim3Backend) and (fallback.requested, fallback.used) == ("gtsam", "sim3")


@needs_gtsam
def test_backend_configs_build_the_same_graph_settings():
    sim3, gtsam_cfg = (backend_config(name) for name in ("sim3", "gtsam"))
    assert {k: v for k, v in sim3.items() if k != "_target_"} == {k: v for k, v in gtsam_cfg.items() if k != "_target_"}
    backend = GtsamBackend(**{k: v for k, v in gtsam_cfg.items() if k != "_target_"})
    assert isinstance(backend, GtsamBackend)
