"""gsplat against giga's torch reference on a CUDA machine, and gsplat's speed; prints JSON.

    python experiments/gpu/check_gsplat.py

1. Random scenes (300 Gaussians, 64x48 and 67x41, several backgrounds): relative error
   ||gsplat - reference|| / ||reference|| of colour, depth, alpha and the gradients of means,
   quats, scales, opacities and colors. The reference runs on the GPU in float64. Opacities stay
   below 0.99 so that gsplat's 0.999 clamp and the reference's 0.99 one never differ; what
   remains is float32 rounding and, for gsplat versions that bound Gaussians at 3 sigma instead
   of the 1/255 ellipse, the faint rims beyond 3 sigma.
2. Forward+backward time of gsplat at 480x145 with 50k Gaussians of the street scene from
   ``experiments/bench/bench_renderer.py`` (best of 20 after warm-up), and the reference's once.

Exits 2 with a JSON error when CUDA or gsplat is missing. The first gsplat call may compile its
CUDA kernels (minutes) when gsplat was installed from source.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

NAMES = ("color", "depth", "alpha", "means", "quats", "scales", "opacities", "colors")


def fail(reason: str) -> None:
    print(json.dumps({"check": "gsplat", "error": reason}, indent=2))
    sys.exit(2)


def random_scene(n: int, width: int, height: int, seed: int):
    """Gaussians [float64, CPU] in front of a random camera, and its pose and K."""
    from giga.geometry import make_pose, so3_exp

    rng = np.random.default_rng(seed)
    pose = make_pose(so3_exp(rng.normal(0, 0.3, 3)), rng.normal(0, 2, 3))
    fx = rng.uniform(0.6, 1.2) * width
    K = np.array([[fx, 0, width / 2 + rng.uniform(-3, 3)], [0, fx, height / 2], [0, 0, 1]])
    z = rng.uniform(1.5, 6, n)
    cam = np.stack([rng.uniform(-0.7, 0.7, n) * z * width / fx, rng.uniform(-0.7, 0.7, n) * z * height / fx, z], 1)
    quats = rng.normal(size=(n, 4))
    arrays = (cam @ pose[:3, :3].T + pose[:3, 3], quats / np.linalg.norm(quats, axis=1, keepdims=True),
              np.exp(rng.uniform(np.log(0.02), np.log(1.0), (n, 3))), rng.uniform(0.05, 0.98, n), rng.random((n, 3)))
    return [torch.tensor(a, dtype=torch.float64) for a in arrays], pose, K


def outputs_and_grads(rasterize, tensors, pose, K, width, height, background, dtype):
    leaves = [t.detach().to("cuda", dtype).requires_grad_(True) for t in tensors]
    images = rasterize(*leaves, pose, K, width, height, background)
    g = torch.Generator().manual_seed(7)
    sum((im * torch.rand(im.shape, generator=g, dtype=torch.float64).to(im)).sum() for im in images).backward()
    return [t.detach().double() for t in (*images, *(leaf.grad for leaf in leaves))]


def parity() -> list[dict]:
    from giga.renderer.rasterize_gsplat import rasterize_gsplat
    from giga.renderer.rasterize_torch import rasterize_torch

    results = []
    for seed, (width, height), background in [(0, (64, 48), (0.0, 0.0, 0.0)), (1, (67, 41), (1.0, 1.0, 1.0)),
                                              (2, (64, 48), (0.2, 0.5, 0.9)), (3, (67, 41), (0.7, 0.1, 0.3))]:
        tensors, pose, K = random_scene(300, width, height, seed)
        ref = outputs_and_grads(rasterize_torch, tensors, pose, K, width, height, background, torch.float64)
        got = outputs_and_grads(rasterize_gsplat, tensors, pose, K, width, height, background, torch.float32)
        errors = {n: float(f"{float((a - b).norm() / b.norm()):.2e}") for n, a, b in zip(NAMES, got, ref, strict=True)}
        results.append({"seed": seed, "size": f"{width}x{height}", "background": background, "relative_error": errors})
    return results


def timing() -> dict:
    from bench_renderer import HEIGHT, WIDTH, K, street_scene

    from giga.renderer.rasterize_gsplat import rasterize_gsplat
    from giga.renderer.rasterize_torch import rasterize_torch

    scene = [t.cuda() for t in street_scene(50_000)]

    def forward_backward(rasterize):
        leaves = [t.detach().clone().requires_grad_(True) for t in scene]
        sum(im.sum() for im in rasterize(*leaves, np.eye(4), K, WIDTH, HEIGHT)).backward()
        torch.cuda.synchronize()

    def best(rasterize, repeat):
        times = []
        for _ in range(repeat):
            start = time.perf_counter()
            forward_backward(rasterize)
            times.append(time.perf_counter() - start)
        return min(times)

    for _ in range(3):  # compile (first call) and warm up
        forward_backward(rasterize_gsplat)
    return {"scene": f"50000 Gaussians, {WIDTH}x{HEIGHT}, street-like",
            "gsplat_forward_backward_s": round(best(rasterize_gsplat, 20), 5),
            "torch_reference_on_gpu_forward_backward_s": round(best(rasterize_torch, 1), 3)}


def main() -> None:
    if not torch.cuda.is_available():
        fail("no CUDA device: run this on a GPU machine")
    try:
        import gsplat
    except ImportError as exc:
        fail(f"gsplat is not installed ({exc}): pip install 'giga-slam[cuda]'")
    scenes = parity()
    worst = max(v for s in scenes for v in s["relative_error"].values())
    record = {"check": "gsplat", "gsplat": getattr(gsplat, "__version__", "?"), "torch": torch.__version__,
              "device": torch.cuda.get_device_name(), "worst_relative_error": worst, "parity": scenes,
              "timing": timing()}
    print(json.dumps(record, indent=2))


if __name__ == "__main__":
    main()
