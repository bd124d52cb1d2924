"""torch.autograd.gradcheck of the CPU rasteriser's hand-written backward, in float64."""

import torch

from giga.renderer.rasterize_cpu import rasterize_cpu


def test_gradcheck_tiny_scene(scene):
    tensors, pose, K = scene(n=6, width=20, height=14, seed=11, behind=0.0)
    tensors[3] = tensors[3].clamp(max=0.6)  # no alpha clamp, no early stop: a smooth function
    leaves = [t.clone().requires_grad_(True) for t in tensors]

    def render(*gaussians):
        return rasterize_cpu(*gaussians, pose, K, 20, 14, (0.3, 0.6, 0.1))

    assert float(render(*leaves)[2].detach().max()) > 0.2, "the Gaussians must be in view"
    assert torch.autograd.gradcheck(render, leaves, eps=1e-6, atol=1e-6, rtol=1e-4)
