"""The whole DF-VO front end on real KITTI 06 frames (1226x370, depth=none): frames/s per backend.

Each backend (built from ``conf/tracker/features``) runs the full tracker: features, matching,
E/H model selection, scale, keyframe gate. The "reference" variant wraps the backend so that
every step extracts the previous frame again, as the reference implementation does; the ratio is
what extracting each frame once buys. ``tracker_ms_outside_features`` is the geometry's share.
Images are decoded before timing.

    python experiments/bench/bench_frontend.py [--frames 30] [--backends orb sift xfeat disk_lightglue aliked_lightglue]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from _common import report
from hydra.utils import instantiate

from giga.data.kitti import KittiOdometry
from giga.testing.configs import composed
from giga.tracker.dfvo.tracker import DFVOTracker
from giga.tracker.features.base import FeatureBackend, Features
from giga.types import TrackingContext

ROOT = Path(__file__).resolve().parents[2]
#: DISK + LightGlue take seconds per frame on a small CPU: fewer frames keep the run in minutes.
SLOW = {"disk_lightglue": 8, "aliked_lightglue": 8, "xfeat": 15}


class ReExtracting(FeatureBackend):
    """The reference pattern: ``match`` extracts its first image again before matching."""

    def __init__(self, inner: FeatureBackend):
        self.inner = inner
        self.images: dict[int, object] = {}  # id(Features) -> the image they came from

    def extract(self, image) -> Features:
        features = self.inner.extract(image)
        self.images[id(features)] = image
        while len(self.images) > 8:  # the tracker's reference is one of the last few frames
            self.images.pop(next(iter(self.images)))
        return features

    def match(self, a: Features, b: Features):
        return self.inner.match(self.inner.extract(self.images[id(a)]), b)


class Timed(FeatureBackend):
    """Counts the seconds spent in the backend, to tell features from geometry."""

    def __init__(self, inner: FeatureBackend):
        self.inner, self.seconds = inner, 0.0

    def extract(self, image) -> Features:
        start = time.perf_counter()
        features = self.inner.extract(image)
        self.seconds += time.perf_counter() - start
        return features

    def match(self, a: Features, b: Features):
        start = time.perf_counter()
        matches = self.inner.match(a, b)
        self.seconds += time.perf_counter() - start
        return matches


def build(config: str, device: str) -> FeatureBackend:
    return instantiate(composed("tracker=dfvo", f"tracker/features={config}", f"device={device}").tracker.features)


def run(backend: FeatureBackend, frames) -> dict:
    """Frames/s of the tracker after its first frame, the ms per frame outside the backend, the models."""
    timed = Timed(backend)
    tracker = DFVOTracker(timed)
    context = TrackingContext()
    models: dict[str, int] = {}
    start = None
    for frame in frames:
        result = tracker.track(frame, None, context)
        context = TrackingContext(previous_pose=result.pose, keyframe_pose=result.pose, keyframe_index=frame.index)
        models[result.diagnostics["model"]] = models.get(result.diagnostics["model"], 0) + 1
        if start is None:  # the first frame only initialises
            start, timed.seconds = time.perf_counter(), 0.0
    wall, n = time.perf_counter() - start, len(frames) - 1
    return {"fps": n / wall, "geometry_ms": 1000 * (wall - timed.seconds) / n, "models": models}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--backends", nargs="+", default=["orb", "sift", "xfeat", "disk_lightglue", "aliked_lightglue"])
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args()
    data = Path(os.environ.get("GIGA_TEST_DATA", ROOT.parent / "shared" / "data")) / "kitti_odometry"
    all_frames = list(KittiOdometry(data, "06", end=args.frames))

    figures: dict = {"frames": args.frames, "image": "1226x370", "device": args.device, "backends": {}}
    for name in args.backends:
        frames = all_frames[: min(args.frames, SLOW.get(name, args.frames))]
        try:
            backend = build(name, args.device)
        except Exception as exc:  # a backend without its package or weights is reported, not fatal
            figures["backends"][name] = {"unavailable": f"{type(exc).__name__}: {exc}"}
            continue
        backend.extract(frames[0].image)  # warm-up (lazy initialisation, allocator)
        ours, reference = run(backend, frames), run(ReExtracting(backend), frames)
        figures["backends"][name] = {
            "frames": len(frames), "fps": round(ours["fps"], 2), "fps_reference_pattern": round(reference["fps"], 2),
            "speedup": round(ours["fps"] / reference["fps"], 2),
            "tracker_ms_outside_features": round(ours["geometry_ms"], 1), "models": ours["models"]}
        print(name, figures["backends"][name], flush=True)
    report("frontend", figures)


if __name__ == "__main__":
    main()
