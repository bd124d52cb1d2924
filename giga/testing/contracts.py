"""Contract tests, one base class per interface, for built-in and third-party components alike.

Subclass in your own test module and say how to build the component::

    from giga.testing.contracts import TrackerContract

    class TestMyTracker(TrackerContract):
        def make(self):
            return MyTracker(...)

pytest collects the inherited tests. Each base checks what the pipeline relies on: types, shapes,
finiteness, that wrong input raises, and where the interface is differentiable, that gradients
flow. ``frames()`` supplies a short synthetic sequence with exact poses and depth; override it to
test on other data.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from giga.geometry import is_finite_pose, make_pose, so3_exp
from giga.interfaces import Backend, DepthModel, LoopDetector, MapRepresentation, Renderer, Tracker
from giga.types import (
    Camera,
    DepthPrediction,
    Frame,
    Gaussians,
    Intrinsics,
    Keyframe,
    LoopCandidate,
    PoseUpdates,
    RenderOutput,
    TrackingContext,
    TrackResult,
)


@lru_cache(maxsize=4)
def synthetic_frames(n: int = 8, width: int = 160, height: int = 48) -> tuple[Frame, ...]:
    """The first ``n`` frames of the embedded synthetic street (cached per process)."""
    from giga.data.synthetic import SyntheticStreet

    return tuple(SyntheticStreet(n_frames=max(n, 40), width=width, height=height, end=n))


def keyframes_from(frames, step: int = 1) -> list[Keyframe]:
    """Keyframes with ground-truth poses and depth, as the pipeline would make them."""
    out = []
    for frame in frames[::step]:
        depth = DepthPrediction(frame.gt_depth, source="gt") if frame.gt_depth is not None else None
        track = TrackResult(pose=frame.gt_pose, is_keyframe=True)
        out.append(Keyframe(id=len(out), frame=frame, pose=frame.gt_pose, depth=depth, track=track))
    return out


class _Contract:
    def make(self):
        raise NotImplementedError("subclasses return a fresh component from make()")

    def frames(self) -> tuple[Frame, ...]:
        return synthetic_frames()

    @pytest.fixture
    def component(self):
        component = self.make()
        yield component
        component.close()

    def test_describe_names_the_class(self, component):
        assert type(component).__name__ in component.describe()

    def test_close_twice_is_harmless(self):
        component = self.make()
        component.close()
        component.close()


class TrackerContract(_Contract):
    def test_interface(self, component):
        assert isinstance(component, Tracker)

    def test_tracks_a_sequence_with_finite_poses(self, component):
        for result in self._track(component, self.frames())[0]:
            assert isinstance(result, TrackResult)
            assert result.pose.shape == (4, 4) and result.pose.dtype == np.float64
            assert is_finite_pose(result.pose)

    def test_a_checkpoint_continues_it_exactly(self, component):
        """A ``Stateful`` tracker saved half-way and loaded into a new one tracks the rest as it would have."""
        from giga.checkpoint import Stateful, decode, encode

        if not isinstance(component, Stateful):
            pytest.skip(f"{type(component).__name__} is not Stateful: runs with it keep no checkpoints")
        frames = self.frames()
        half = len(frames) // 2
        _, carry = self._track(component, frames[:half])
        restored = self.make()
        try:
            restored.load_state_dict(decode(encode(component.state_dict())))
            expected, _ = self._track(component, frames[half:], carry)
            got, _ = self._track(restored, frames[half:], carry)
        finally:
            restored.close()
        assert expected
        for a, b in zip(expected, got, strict=True):
            np.testing.assert_array_equal(a.pose, b.pose)
            assert a.is_keyframe == b.is_keyframe and a.tracking_lost == b.tracking_lost

    @staticmethod
    def _track(tracker, frames, carry=(TrackingContext(), None, None)):
        """Track ``frames`` with the context the pipeline would give; returns the results and what
        carries on to the next frame (context, last keyframe pose and index)."""
        context, kf_pose, kf_index = carry
        results = []
        for frame in frames:
            depth = DepthPrediction(frame.gt_depth) if frame.gt_depth is not None else None
            result = tracker.track(frame, depth, context)
            results.append(result)
            if result.is_keyframe or kf_pose is None:
                kf_pose, kf_index = result.pose, frame.index
            context = TrackingContext(previous_pose=result.pose, keyframe_pose=kf_pose, keyframe_index=kf_index)
        return results, (context, kf_pose, kf_index)


class DepthModelContract(_Contract):
    def test_interface(self, component):
        assert isinstance(component, DepthModel)

    def test_prediction_matches_the_frame(self, component):
        frame = self.frames()[0]
        pred = component.predict(frame)
        if pred is None:
            return
        assert isinstance(pred, DepthPrediction)
        assert pred.depth.shape == (frame.height, frame.width)
        assert pred.depth.dtype == np.float32
        valid = pred.valid_mask()
        assert valid.any(), "a depth model must predict some valid depth on a textured street"
        assert np.all(pred.depth[valid] > 0)
        assert pred.is_metric == component.is_metric


def random_gaussians(n: int = 200, seed: int = 0, requires_grad: bool = False, depth: float = 5.0) -> Gaussians:
    """Gaussians scattered in front of an identity camera looking down +z."""
    import torch

    g = torch.Generator().manual_seed(seed)
    means = torch.randn(n, 3, generator=g, dtype=torch.float32) * torch.tensor([1.0, 0.4, 0.5])
    means[:, 2] += depth
    quats = torch.nn.functional.normalize(torch.randn(n, 4, generator=g), dim=-1)
    scales = 0.05 + 0.1 * torch.rand(n, 3, generator=g)
    opacities = 0.2 + 0.7 * torch.rand(n, generator=g)
    colors = torch.rand(n, 3, generator=g)
    tensors = [t.requires_grad_(requires_grad) for t in (means, quats, scales, opacities, colors)]
    return Gaussians(*tensors)


def identity_camera(width: int = 64, height: int = 48) -> Camera:
    return Camera(np.eye(4), Intrinsics(0.8 * width, 0.8 * width, width / 2, height / 2, width, height))


class RendererContract(_Contract):
    def test_interface(self, component):
        assert isinstance(component, Renderer)

    def test_output_shapes_and_ranges(self, component):
        cam = identity_camera()
        out = component.render(random_gaussians(), cam)
        assert isinstance(out, RenderOutput)
        h, w = cam.intrinsics.height, cam.intrinsics.width
        assert tuple(out.color.shape) == (h, w, 3)
        assert tuple(out.depth.shape) == (h, w)
        assert tuple(out.alpha.shape) == (h, w)
        assert float(out.alpha.min()) >= 0.0 and float(out.alpha.max()) <= 1.0 + 1e-5
        assert float(out.alpha.max()) > 0.1, "Gaussians in front of the camera must be visible"

    def test_gradients_flow(self, component):
        g = random_gaussians(requires_grad=True)
        out = component.render(g, identity_camera())
        (out.color.sum() + out.depth.sum() + out.alpha.sum()).backward()
        for name in ("means", "scales", "opacities", "colors", "quats"):
            grad = getattr(g, name).grad
            assert grad is not None and bool(grad.abs().sum() > 0), f"no gradient reaches {name}"

    def test_wrong_shapes_raise(self, component):
        import torch

        g = random_gaussians()
        bad = Gaussians(g.means[:, :2], g.quats, g.scales, g.opacities, g.colors)
        with pytest.raises((ValueError, TypeError)):
            component.render(bad, identity_camera())
        bad = Gaussians(g.means, g.quats, g.scales, g.opacities[:-1], torch.ones(3))
        with pytest.raises((ValueError, TypeError)):
            component.render(bad, identity_camera())


class MapContract(_Contract):
    renderer_factory = None  # set to a callable returning a Renderer for optimize()

    def test_interface(self, component):
        assert isinstance(component, MapRepresentation)

    def test_insert_grows_and_decodes(self, component):
        kfs = keyframes_from(self.frames(), step=4)
        component.insert(kfs[0])
        camera = Camera(kfs[0].pose, kfs[0].frame.intrinsics)
        gaussians = component.gaussians_for(camera)
        assert len(gaussians) > 0
        assert gaussians.means.shape[1] == 3 and gaussians.colors.shape == gaussians.means.shape
        assert isinstance(component.stats(), dict)

    def test_identity_update_keeps_the_map(self, component):
        import torch

        kf = keyframes_from(self.frames(), step=4)[0]
        component.insert(kf)
        camera = Camera(kf.pose, kf.frame.intrinsics)
        before = component.gaussians_for(camera).means.detach().clone()
        component.apply_pose_updates(PoseUpdates((0,), kf.pose[None], kf.pose[None]))
        after = component.gaussians_for(camera).means.detach()
        assert before.shape == after.shape and torch.allclose(before, after, atol=1e-5)


class LoopDetectorContract(_Contract):
    def test_interface(self, component):
        assert isinstance(component, LoopDetector)

    def test_no_loop_in_a_short_forward_drive(self, component):
        for kf in keyframes_from(self.frames()):
            candidates = component.add_keyframe(kf)
            assert isinstance(candidates, list)
            assert all(isinstance(c, LoopCandidate) for c in candidates)
            assert not candidates, "a few keyframes of a straight drive hold no revisit"

    def test_drain_returns_what_is_left_as_a_list(self, component):
        self.test_no_loop_in_a_short_forward_drive(component)
        assert component.drain() == []


class BackendContract(_Contract):
    def test_interface(self, component):
        assert isinstance(component, Backend)

    def _keyframes(self, n: int = 6) -> list[Keyframe]:
        poses = [make_pose(so3_exp(np.array([0, 0.05 * i, 0])), [0.1 * i, 0, i]) for i in range(n)]
        frame = self.frames()[0]
        return [Keyframe(i, frame, p, None, TrackResult(p, True)) for i, p in enumerate(poses)]

    def test_consistent_loop_keeps_poses(self, component):
        kfs = self._keyframes()
        for kf in kfs:
            component.add_keyframe(kf)
        rel = np.linalg.inv(kfs[0].pose) @ kfs[-1].pose
        component.add_loop(LoopCandidate(query_id=len(kfs) - 1, match_id=0, score=1.0, match_T_query=rel))
        updates = component.optimize()
        if updates is None:
            return
        for kf_id, new in zip(updates.keyframe_ids, updates.new_poses, strict=True):
            assert np.allclose(new, kfs[kf_id].pose, atol=1e-4)
