"""Renderer forward+backward on a street-like scene: the native CPU rasteriser vs the torch reference.

50k Gaussians at 480x145 (KITTI's camera scaled to 480 wide): a road, two facades and some clutter
between 2 and 60 m, sizes 0.05-0.5 m. Both run in the same process on the same scene; the ratio is
measured (against the reference's faster thread count), and the images are compared as a check
that both drew the same thing.

    python experiments/bench/bench_renderer.py [--n 50000] [--repeat 10] [--rounds 2] [--threads N]
"""

from __future__ import annotations

import argparse
import os

import numpy as np
import torch
from _common import best_of, report

from giga.renderer.rasterize_cpu import extension, rasterize_cpu
from giga.renderer.rasterize_torch import rasterize_torch

WIDTH, HEIGHT = 480, 145
K = np.array([[278.0, 0.0, 235.0], [0.0, 278.0, 71.6], [0.0, 0.0, 1.0]])


def street_scene(n: int = 50_000, seed: int = 0) -> list[torch.Tensor]:
    """[means, quats, scales, opacities, colors] (float32) in the frame of an identity camera."""
    g = torch.Generator().manual_seed(seed)

    def u(*shape):
        return torch.rand(*shape, generator=g)

    z = 2 + 58 * u(n) ** 1.5  # denser near the camera
    kind = u(n)  # 40 % road, 50 % facades, 10 % clutter
    side = torch.where(u(n) < 0.5, -1.0, 1.0)
    x = torch.where(kind < 0.4, (u(n) - 0.5) * 12, side * (6 + 3 * u(n)))
    y = torch.where(kind < 0.4, 1.6 + 0.05 * torch.randn(n, generator=g), 1.6 - 7 * u(n))
    clutter = kind > 0.9
    x = torch.where(clutter, (u(n) - 0.5) * 16, x)
    y = torch.where(clutter, 1.6 - 4 * u(n), y)
    quats = torch.nn.functional.normalize(torch.randn(n, 4, generator=g), dim=-1)
    return [torch.stack([x, y, z], -1), quats, 0.05 + 0.45 * u(n, 3), 0.2 + 0.8 * u(n), u(n, 3)]


def forward_backward(rasterize, scene: list[torch.Tensor]) -> tuple[torch.Tensor, ...]:
    """One render of colour, depth and alpha and the backward of their sum; returns the images."""
    leaves = [t.detach().clone().requires_grad_(True) for t in scene]
    images = rasterize(*leaves, np.eye(4), K, WIDTH, HEIGHT, (0.0, 0.0, 0.0))
    sum(im.sum() for im in images).backward()
    return tuple(im.detach() for im in images)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=50_000)
    parser.add_argument("--repeat", type=int, default=10, help="CPU timings per round")
    parser.add_argument("--rounds", type=int, default=2, help="interleaved rounds of reference and CPU timings")
    parser.add_argument("--threads", type=int, default=torch.get_num_threads())
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    scene = street_scene(args.n)
    load = os.getloadavg()[0]
    extension()  # compile or load before timing
    cpu_images = forward_backward(rasterize_cpu, scene)
    # Interleaved rounds, best of each, so that both sides see the machine's load alike. The
    # reference runs at one thread and at --threads (busy machines can favour either); the
    # speedup is against its faster run.
    cpu_s, cpu_forward_s, torch_s, torch_images = [], [], {}, []
    for _ in range(args.rounds):
        for threads in sorted({1, args.threads}):
            torch.set_num_threads(threads)
            run = best_of(lambda: torch_images.append(forward_backward(rasterize_torch, scene)), repeat=1)
            torch_s[threads] = min(torch_s.get(threads, run), run)
        torch.set_num_threads(args.threads)
        cpu_s.append(best_of(lambda: forward_backward(rasterize_cpu, scene), repeat=args.repeat))
        cpu_forward_s.append(best_of(lambda: rasterize_cpu(*scene, np.eye(4), K, WIDTH, HEIGHT), repeat=args.repeat))
    cpu_s, cpu_forward_s = min(cpu_s), min(cpu_forward_s)
    errors = {name: float((a - b).norm() / b.norm())
              for name, a, b in zip(("color", "depth", "alpha"), cpu_images, torch_images[0], strict=True)}
    report("renderer", {
        "scene": f"{args.n} Gaussians, {WIDTH}x{HEIGHT}, street-like, 2-60 m",
        "threads": args.threads,
        "load_average_before": round(load, 2),  # other processes on the machine slow both sides
        "cpu_forward_backward_s": round(cpu_s, 4),
        "cpu_forward_s": round(cpu_forward_s, 4),
        "torch_forward_backward_s": {f"{k} threads": round(v, 3) for k, v in torch_s.items()},
        "speedup": round(min(torch_s.values()) / cpu_s, 1),
        "cpu_vs_torch_relative_error": {k: float(f"{v:.2e}") for k, v in errors.items()},
    })


if __name__ == "__main__":
    main()
