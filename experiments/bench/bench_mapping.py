"""One mapping step of the hash LoD map on the synthetic street: the paper's insertion against giga's.

Keyframes every 4th frame of the embedded street at 480x144 with GT poses and depth are inserted and
optimised one after another, as the pipeline does (each keyframe, then a step over the window of the
last 6). Two maps in the same run: the paper's insertion (every new voxel, `insertion.coverage_alpha=0`) and
the CPU preset's (`insertion.coverage_alpha=0.5`: only where the map does not draw yet). Both decode only
Gaussians with opacity >= 1/255 (exact: weaker ones change no pixel). Printed: seconds per step
(one step = decode, render, loss and backward of every window view, and the Adam step), Gaussians
per view, PSNR of the last window, and the ratios.

    python experiments/bench/bench_mapping.py [--frames 40] [--every 4] [--steps 3] [--threads 1]
"""

from __future__ import annotations

import argparse
import os

import numpy as np
import torch
from _common import best_of, report

from giga.map.hash_lod.map import HashLoDMap
from giga.renderer.renderers import CpuRenderer
from giga.testing.contracts import keyframes_from, synthetic_frames


def build(kfs, renderer, steps: int, **kwargs) -> tuple[HashLoDMap, dict]:
    """A map grown and optimised over ``kfs`` as the pipeline would (window of the last 6)."""
    m = HashLoDMap(device="cpu", iterations=steps, **kwargs)
    out = {}
    for i, kf in enumerate(kfs):
        m.insert(kf)
        out = m.optimize(kfs[max(0, i - 5):i + 1], renderer)
    return m, out


def measure(kfs, renderer, steps: int, repeat: int, **kwargs) -> dict:
    m, out = build(kfs, renderer, steps, **kwargs)
    window = kfs[-6:]
    m.iterations = 1
    seconds = best_of(lambda: m.optimize(window, renderer), repeat)
    views = [m._views.view(kf) for kf in window]
    gaussians = [len(m.gaussians_for(v.camera)) for v in views]
    return {"s_per_step": round(seconds, 3), "gaussians_per_view": int(np.mean(gaussians)),
            "n_anchors": m.stats()["n_anchors"], "psnr_last_window": round(out["psnr"], 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=40)
    parser.add_argument("--every", type=int, default=4, help="a keyframe every this many frames")
    parser.add_argument("--steps", type=int, default=3, help="steps per keyframe while growing the map")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    kfs = keyframes_from(synthetic_frames(args.frames, 480, 144), step=args.every)
    renderer = CpuRenderer()
    paper = measure(kfs, renderer, args.steps, args.repeat, insertion={"sky_distance": 1000.0, "coverage_alpha": 0.0})
    preset = measure(kfs, renderer, args.steps, args.repeat, insertion={"sky_distance": 1000.0, "coverage_alpha": 0.5})
    report("bench_mapping", {
        "keyframes": len(kfs), "threads": args.threads, "load_average": os.getloadavg()[0],
        "paper_insertion": paper, "cpu_preset_insertion": preset,
        "step_speedup": round(paper["s_per_step"] / preset["s_per_step"], 2),
        "gaussian_ratio": round(paper["gaussians_per_view"] / preset["gaussians_per_view"], 2),
    })


if __name__ == "__main__":
    main()
