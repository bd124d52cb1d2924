"""The native CPU rasteriser against the pure-torch reference: images and every gradient.

The reference runs in float64, the CPU kernel in float32 (and float64, which must agree to
rounding). Relative error is ||a - b|| / ||b|| over a whole image or gradient tensor.
"""

import pytest
import torch

import giga.renderer.rasterize_torch as reference
from giga.renderer.rasterize_cpu import rasterize_cpu
from giga.renderer.rasterize_torch import rasterize_torch

NAMES = ("color", "depth", "alpha", "means", "quats", "scales", "opacities", "colors")


def outputs_and_grads(rasterize, tensors, pose, K, width, height, background, dtype):
    """The three images and the gradients of a random weighting of all of them."""
    leaves = [t.detach().to(dtype).requires_grad_(True) for t in tensors]
    images = rasterize(*leaves, pose, K, width, height, background)
    g = torch.Generator().manual_seed(7)
    loss = sum((im * torch.rand(im.shape, generator=g, dtype=torch.float64).to(dtype)).sum() for im in images)
    loss.backward()
    return [t.detach().double() for t in (*images, *(leaf.grad for leaf in leaves))]


def relative_errors(a, b):
    return {name: float((x - y).norm() / y.norm()) for name, x, y in zip(NAMES, a, b, strict=True)}


CASES = [  # (seed, width, height, background)
    (0, 64, 48, (0.0, 0.0, 0.0)),
    (1, 67, 41, (1.0, 1.0, 1.0)),
    (2, 64, 48, (0.2, 0.5, 0.9)),
    (3, 67, 41, (0.7, 0.1, 0.3)),
]


@pytest.mark.parametrize(("seed", "width", "height", "background"), CASES)
def test_cpu_matches_reference(scene, seed, width, height, background):
    tensors, pose, K = scene(n=300, width=width, height=height, seed=seed)
    ref = outputs_and_grads(rasterize_torch, tensors, pose, K, width, height, background, torch.float64)
    got = outputs_and_grads(rasterize_cpu, tensors, pose, K, width, height, background, torch.float32)
    errors = relative_errors(got, ref)
    assert max(errors.values()) <= 1e-4, errors
    exact = relative_errors(outputs_and_grads(rasterize_cpu, tensors, pose, K, width, height, background,
                                              torch.float64), ref)
    assert max(exact.values()) <= 1e-10, exact


def test_scenes_exercise_the_stop_and_clamp_rules(scene, monkeypatch):
    """Without the early stop or the alpha clamp the reference renders differently: both are tested."""
    for seed, width, height, background in CASES:
        tensors, pose, K = scene(n=300, width=width, height=height, seed=seed)
        base = rasterize_torch(*tensors, pose, K, width, height, background)[0]
        for rule, value in (("T_MIN", 0.0), ("ALPHA_MAX", 1.0)):
            with monkeypatch.context() as m:
                m.setattr(reference, rule, value)
                changed = rasterize_torch(*tensors, pose, K, width, height, background)[0]
            assert not torch.equal(changed, base), f"seed {seed}: the {rule} rule never fires"
