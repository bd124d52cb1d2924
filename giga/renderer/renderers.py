"""giga's renderers: one ``Renderer`` per rasteriser backend, each a thin call of its entry point.

``renderer=cpu`` (native C++, the default without CUDA), ``renderer=torch`` (the pure-torch
reference: any device, slow) and ``renderer=gsplat`` (CUDA). All three return the same
``RenderOutput``: ``depth`` is the alpha-weighted view-space z, not divided by alpha; use
``expected_depth`` for the depth of the surface seen.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence

import torch

from giga.device import resolve_device
from giga.errors import ComponentUnavailable
from giga.interfaces import Renderer
from giga.renderer.rasterize_cpu import build_problem, rasterize_cpu
from giga.renderer.rasterize_gsplat import rasterize_gsplat
from giga.renderer.rasterize_torch import rasterize_torch
from giga.types import Camera, Gaussians, RenderOutput


def expected_depth(out: RenderOutput, min_alpha: float = 1e-3) -> torch.Tensor:
    """[H, W] depth divided by alpha (z of what is seen), 0 where alpha < ``min_alpha``."""
    return torch.where(out.alpha >= min_alpha, out.depth / out.alpha.clamp(min=min_alpha), 0.0)


class _EntryPointRenderer(Renderer):
    """Unpacks ``Gaussians`` and ``Camera`` for a functional rasteriser."""

    @abstractmethod
    def _rasterize(self, *args) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """A rasteriser entry point's call: (means, ..., colors, world_T_cam, K, width, height, background)."""

    def render(
        self, gaussians: Gaussians, camera: Camera, background: Sequence[float] = (0.0, 0.0, 0.0)
    ) -> RenderOutput:
        if not isinstance(gaussians, Gaussians) or not isinstance(camera, Camera):
            raise TypeError(f"render needs Gaussians and a Camera, got {type(gaussians).__name__}, "
                            f"{type(camera).__name__}")
        g, intr = gaussians, camera.intrinsics
        color, depth, alpha = self._rasterize(g.means, g.quats, g.scales, g.opacities, g.colors,
                                              camera.world_T_cam, intr.K, intr.width, intr.height, background)
        return RenderOutput(color=color, depth=depth, alpha=alpha, n_gaussians=len(g))


class TorchRenderer(_EntryPointRenderer):
    """The pure-torch reference (``rasterize_torch``): on the Gaussians' device, slow but plain."""

    def _rasterize(self, *args):
        return rasterize_torch(*args)


class CpuRenderer(_EntryPointRenderer):
    """The native CPU rasteriser (``rasterize_cpu``); its extension is compiled on the first render."""

    def __init__(self) -> None:
        problem = build_problem()
        if problem:
            raise ComponentUnavailable(problem, fallback="torch")

    def _rasterize(self, *args):
        return rasterize_cpu(*args)


class GsplatRenderer(_EntryPointRenderer):
    """gsplat's CUDA rasteriser (``rasterize_gsplat``); Gaussians are moved to ``device`` to render."""

    def __init__(
        self,
        device: str = "auto",  # auto, cuda or cuda:N: the CUDA device the Gaussians are moved to, to render
    ) -> None:
        if not torch.cuda.is_available():
            raise ComponentUnavailable("renderer=gsplat needs CUDA and this machine has none", fallback="cpu")
        self.device = resolve_device(device)
        if self.device.type != "cuda":
            raise ComponentUnavailable(f"renderer=gsplat needs a CUDA device, got device={device}", fallback="cpu")
        try:
            import gsplat  # noqa: F401
        except ImportError as exc:
            raise ComponentUnavailable(f"renderer=gsplat needs gsplat ({exc}): pip install 'giga-slam[cuda]'",
                                       fallback="cpu") from exc

    def _rasterize(self, means, quats, scales, opacities, colors, *camera):
        tensors = (t.to(self.device) for t in (means, quats, scales, opacities, colors))
        return rasterize_gsplat(*tensors, *camera)
