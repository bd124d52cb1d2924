"""Orchestrator overhead: the pipeline's per-frame bookkeeping against calling the tracker directly.

Both loops run the same ground-truth tracker over the same in-memory frames, so the ratio is the
cost of the pipeline itself (records, keyframes, contexts, callbacks).

    python experiments/bench/bench_pipeline.py
"""

from __future__ import annotations

import numpy as np
from _common import best_of, report

from giga.callbacks.progress import ProgressCallback
from giga.geometry import make_pose, so3_exp
from giga.pipeline import Components, Pipeline
from giga.tracker.ground_truth import GroundTruthTracker
from giga.types import Frame, Intrinsics, TrackingContext

N = 5000


def frames() -> list[Frame]:
    image = np.zeros((48, 160, 3), np.uint8)
    K = Intrinsics(96.0, 96.0, 80.0, 24.0, 160, 48)
    return [Frame(i, 0.1 * i, image, K, make_pose(so3_exp(np.array([0, 0.01 * i, 0])), [0, 0, 0.8 * i]))
            for i in range(N)]


def main() -> None:
    seq = frames()
    tracker = GroundTruthTracker()

    def bare():
        context = TrackingContext()
        for f in seq:
            r = tracker.track(f, None, context)
            context = TrackingContext(previous_pose=r.pose, keyframe_pose=r.pose, keyframe_index=f.index)

    def pipeline():
        Pipeline(Components(tracker=tracker), [ProgressCallback(N, mode="none")]).run(seq)

    t_bare, t_pipe = best_of(bare), best_of(pipeline)
    report("pipeline_overhead", {
        "frames": N, "bare_tracker_loop_s": round(t_bare, 4), "pipeline_s": round(t_pipe, 4),
        "pipeline_us_per_frame": round(1e6 * t_pipe / N, 1), "ratio_pipeline_over_bare": round(t_pipe / t_bare, 2),
    })


if __name__ == "__main__":
    main()
