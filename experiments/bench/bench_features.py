"""Feature front ends on real KITTI 06 frames at full resolution (1226x370): frames/s per backend.

Two patterns over the same frames: the tracker's (extract each frame once, match it against the
previous frame's features) and the reference implementation's (extract both frames again at every
step). Each backend is built from its config in ``conf/tracker/features``; ``--variant`` adds one
with overrides, e.g. ``--variant disk_lightglue:mixed_precision=true``.

    python experiments/bench/bench_features.py [--frames 20] [--backends orb sift xfeat disk_lightglue]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import torch
from _common import report
from hydra.utils import instantiate
from omegaconf import OmegaConf

from giga.data.kitti import KittiOdometry
from giga.testing.configs import composed

ROOT = Path(__file__).resolve().parents[2]


def build(config: str, overrides: dict, device: str):
    node = composed("tracker=dfvo", f"tracker/features={config}", f"device={device}").tracker.features
    return instantiate(OmegaConf.merge(node, overrides))


def tracker_pattern(backend, images) -> np.ndarray:
    """[steps, 2] seconds of (extract the new frame, match it against the previous frame's features)."""
    times, previous = [], backend.extract(images[0])
    for image in images[1:]:
        t0 = time.perf_counter()
        current = backend.extract(image)
        t1 = time.perf_counter()
        backend.match(previous, current)
        times.append((t1 - t0, time.perf_counter() - t1))
        previous = current
    return np.array(times)


def reference_pattern(backend, images) -> np.ndarray:
    """[steps] seconds when both frames are extracted again at every step."""
    times = []
    for a, b in zip(images[:-1], images[1:], strict=True):
        t0 = time.perf_counter()
        backend.match(backend.extract(a), backend.extract(b))
        times.append(time.perf_counter() - t0)
    return np.array(times)


def parse_variant(text: str) -> tuple[str, str, dict]:
    config, _, assignments = text.partition(":")
    overrides = {k: OmegaConf.create(f"v: {v}").v for k, v in (a.split("=", 1) for a in assignments.split(","))}
    return f"{config}[{assignments}]", config, overrides


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=os.environ.get("GIGA_TEST_DATA", "../shared/data"))
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--repeat", type=int, default=3, help="runs of each pattern; each step's fastest counts")
    parser.add_argument("--backends", nargs="*", default=["orb", "sift", "xfeat", "disk_lightglue"])
    parser.add_argument("--variant", action="append", default=[], help="CONFIG:key=value[,key=value]")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's, one per core)")
    parser.add_argument("--tag", default="", help="suffix of the results file, features<tag>.json")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)

    dataset = KittiOdometry(Path(args.data) / "kitti_odometry", "06")
    images = [dataset.frame(i).image for i in range(args.frames)]
    runs = [(name, name, {}) for name in args.backends] + [parse_variant(v) for v in args.variant]
    figures = {"frames": args.frames, "resolution": f"{images[0].shape[1]}x{images[0].shape[0]}",
               "device": args.device, "torch_threads": torch.get_num_threads(),
               "load_average_before": os.getloadavg()[0], "backends": {}}
    for name, config, overrides in runs:
        backend = build(config, overrides, args.device)
        backend.extract(images[0])  # warm-up: lazy initialisation, allocator
        # fastest of the runs step by step: robust to other processes sharing the cores
        tracker = np.min([tracker_pattern(backend, images) for _ in range(args.repeat)], axis=0)  # [steps, 2]
        reference = np.min([reference_pattern(backend, images) for _ in range(args.repeat)], axis=0)  # [steps]
        per_frame, per_step = float(tracker.sum(1).mean()), float(reference.mean())
        figures["backends"][name] = {
            "tracker_s_per_frame": round(per_frame, 4), "tracker_frames_per_s": round(1 / per_frame, 2),
            "reference_s_per_frame": round(per_step, 4), "reference_frames_per_s": round(1 / per_step, 2),
            "speedup": round(per_step / per_frame, 2),
            "extract_ms": round(1000 * float(tracker[:, 0].mean()), 1),
            "match_ms": round(1000 * float(tracker[:, 1].mean()), 1),
        }
        print(name, figures["backends"][name], flush=True)
    figures["load_average_after"] = os.getloadavg()[0]
    report(f"features{args.tag}", figures)


if __name__ == "__main__":
    main()
