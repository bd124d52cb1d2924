"""The renderers pass the contract every Renderer must, and their configs build them."""

import pytest
import torch

from giga.build import instantiate
from giga.errors import ComponentUnavailable
from giga.renderer.renderers import CpuRenderer, GsplatRenderer, TorchRenderer, expected_depth
from giga.testing.configs import composed
from giga.testing.contracts import RendererContract, identity_camera, random_gaussians


class TestTorchRenderer(RendererContract):
    def make(self):
        return TorchRenderer()


class TestCpuRenderer(RendererContract):
    def make(self):
        return CpuRenderer()


@pytest.mark.parametrize(("option", "cls"), [("cpu", CpuRenderer), ("torch", TorchRenderer)])
def test_config_builds_the_renderer(option, cls):
    assert isinstance(instantiate(composed(f"renderer={option}").renderer, "renderer"), cls)


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_gsplat_without_cuda_falls_back_to_cpu():
    with pytest.raises(ComponentUnavailable) as info:
        instantiate(composed("renderer=gsplat").renderer, "renderer")
    assert info.value.fallbacks == ("cpu",)
    with pytest.raises(ComponentUnavailable):
        GsplatRenderer(device="cpu")


def test_expected_depth_divides_by_alpha():
    out = CpuRenderer().render(random_gaussians(), identity_camera())
    seen = out.alpha > 0.5
    assert torch.allclose(expected_depth(out)[seen], out.depth[seen] / out.alpha[seen])
    assert float(expected_depth(out)[out.alpha < 1e-3].abs().max()) == 0.0
