"""The map on its own thread: the same map as inline, tracking waits when it falls behind, and a run
stopped by an error or Ctrl-C ends promptly with what was done."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
import torch

from giga.callbacks.base import Callback
from giga.data.synthetic import SyntheticStreet
from giga.depth.ground_truth import GroundTruthDepth
from giga.map.hash_lod.map import HashLoDMap
from giga.pipeline import Components, Pipeline
from giga.renderer.renderers import CpuRenderer
from giga.tracker.dfvo.tracker import DFVOTracker
from giga.tracker.features.opencv import SIFTFeatures
from giga.tracker.ground_truth import GroundTruthTracker


@pytest.fixture(scope="module")
def street():
    return SyntheticStreet(n_frames=30, width=320, height=96)


def _map(**kw) -> HashLoDMap:
    return HashLoDMap(device="cpu", iterations=2, refine_iterations=5, render_width=160, threads=1, **kw)


def _timeless(result) -> list[dict]:
    return [{k: v for k, v in s.items() if not k.endswith("s_per_iteration")} for s in result.map_stats]


def test_the_map_on_its_thread_equals_the_map_inline(street):
    """The map sees the same calls in the same order, so with a tracker that does not read it the run
    is the same to the bit: trajectory, every mapping step's figures, every map tensor."""
    runs = []
    for asynchronous in (False, True):
        c = Components(tracker=DFVOTracker(SIFTFeatures()), depth=GroundTruthDepth(), map=_map(),
                       renderer=CpuRenderer())
        try:
            result = Pipeline(c, map_asynchronous=asynchronous).run(street)
            params = {name: e.value.detach().clone() for name, e in c.map.params._entries.items()}
        finally:
            c.close()
        assert result.completed and len(result.keyframes) >= 4
        runs.append((result, params))
    (inline, inline_params), (threaded, threaded_params) = runs
    np.testing.assert_array_equal(threaded.poses(), inline.poses())
    assert _timeless(threaded) == _timeless(inline) and len(inline.map_stats) == len(inline.keyframes) + 1
    for name, value in inline_params.items():
        torch.testing.assert_close(threaded_params[name], value, rtol=0, atol=0, msg=name)
    assert threaded.stage_s["mapping"] > 0 and "mapping_wait" in threaded.stage_s


class _GatedMap(HashLoDMap):
    """A real map whose mapping steps wait for the test to let them through."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.gate, self.started = threading.Semaphore(0), 0

    def optimize(self, keyframes, renderer):
        if keyframes:  # the resume hand-over passes none
            self.started += 1
            if not self.gate.acquire(timeout=30):
                raise TimeoutError("the test never let the mapping step through")
        return super().optimize(keyframes, renderer)


class _Keyframes(Callback):
    def __init__(self, stop_at: int | None = None):
        self.count, self.stop_at = 0, stop_at

    def on_keyframe(self, result, kf):
        self.count += 1
        if self.count == self.stop_at:
            raise KeyboardInterrupt


def _gt_components(m) -> Components:
    return Components(tracker=GroundTruthTracker(max_interval=2), depth=GroundTruthDepth(), map=m,
                      renderer=CpuRenderer())


def test_tracking_waits_when_the_map_is_max_behind_keyframes_behind(street):
    m = _GatedMap(device="cpu", iterations=1, refine_iterations=0, render_width=160, threads=1)
    seen = _Keyframes()
    pipeline = Pipeline(_gt_components(m), [seen], map_asynchronous=True, map_max_behind=2)
    done = {}
    runner = threading.Thread(target=lambda: done.setdefault("result", pipeline.run(street)))
    runner.start()
    time.sleep(3.0)
    # the thread holds the first keyframe's step, two more are queued, and tracking waits to queue a fourth
    assert m.started == 1 and seen.count == 4 and runner.is_alive()
    for _ in range(100):
        m.gate.release()
    runner.join(60)
    result = done["result"]
    assert result.completed and len(result.map_stats) == len(result.keyframes) == seen.count
    assert result.stage_s["mapping_wait"] > 2.0


def test_ctrl_c_while_the_map_is_busy_ends_the_run_promptly(street):
    m = _GatedMap(device="cpu", iterations=1, refine_iterations=0, render_width=160, threads=1)
    pipeline = Pipeline(_gt_components(m), [_Keyframes(stop_at=3)], map_asynchronous=True, map_max_behind=4)
    releaser = threading.Timer(1.0, m.gate.release)  # only the step in hand finishes
    releaser.start()
    start = time.perf_counter()
    result = pipeline.run(street)
    assert time.perf_counter() - start < 5.0
    assert result.interrupted and result.error.startswith("KeyboardInterrupt")
    assert len(result.map_stats) == 1 and m.started == 1  # the one queued behind it was dropped
    assert len(result.keyframes) == 3 and np.isfinite(result.poses()).all()


class _BrokenMap(HashLoDMap):
    """A real map whose third mapping step fails."""

    steps = 0

    def optimize(self, keyframes, renderer):
        if self.steps == 2:
            raise ValueError("out of anchors")
        self.steps += 1
        return super().optimize(keyframes, renderer)


def test_a_failure_on_the_map_thread_stops_the_run_with_its_message(street):
    m = _BrokenMap(device="cpu", iterations=1, refine_iterations=0, render_width=160, threads=1)
    result = Pipeline(_gt_components(m), map_asynchronous=True).run(street)
    assert not result.completed and not result.interrupted
    assert "giga-map thread failed: out of anchors" in result.error
    assert len(result.map_stats) == 2 and len(result.frames) < len(street)
    assert np.isfinite(result.poses()).all()
