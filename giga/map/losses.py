"""The map losses of the paper and the reference, one function per term; shared by both maps.

Images are [H, W, 3] in [0, 1], depth [H, W]. Every term is a mean, so weights do not depend on
the render size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from giga.map.views import View
from giga.types import RenderOutput


@dataclass(frozen=True)
class LossWeights:
    """Defaults are the reference's mapping loss; D-SSIM and smoothness are the paper's terms, which
    the reference leaves out."""

    l1: float = 0.95  # colour L1 (after exposure)
    dssim: float = 0.0  # 1 - SSIM: the paper's D-SSIM term, off in the authors' code (0: off)
    depth: float = 0.05  # L1 to the prior depth where it is valid
    isotropy: float = 10.0  # MonoGS isotropy: how far the rendered Gaussians' scales stray from round
    smooth: float = 0.0  # the paper's edge-aware depth smoothness (eq. smoothloss), off in the authors' code (0: off)


def expose(color: torch.Tensor, exposure: torch.Tensor) -> torch.Tensor:
    """Per-frame affine exposure: exp(a) * color + b, exposure = (a, b); (0, 0) is the identity."""
    return torch.exp(exposure[0]) * color + exposure[1]


def l1(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    return (pred - target).abs().mean()


def dssim(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """1 - SSIM (11 x 11 Gaussian window, kornia)."""
    from kornia.metrics import ssim

    p, t = pred.permute(2, 0, 1)[None], target.permute(2, 0, 1)[None]
    return 1.0 - ssim(p, t, window_size=11).mean()


def depth_l1(depth: torch.Tensor, prior: torch.Tensor) -> torch.Tensor:
    """Mean |rendered - prior| over pixels where the prior is valid (> 0); 0 when none is."""
    valid = prior > 0
    if not bool(valid.any()):
        return depth.sum() * 0.0
    return (depth[valid] - prior[valid]).abs().mean()


def edge_aware_smoothness(depth: torch.Tensor, edges: torch.Tensor) -> torch.Tensor:
    """Paper eq. smoothloss (Chung et al. 2023): squared depth difference of horizontal and vertical
    neighbours, counted only for pairs that do not form an edge, i.e. neither pixel is a Canny edge
    pixel of the image. Mean over the counted pairs: smooth within regions, free across edges."""
    dx = (depth[:, 1:] - depth[:, :-1]) ** 2
    dy = (depth[1:, :] - depth[:-1, :]) ** 2
    keep_x = ~(edges[:, 1:] | edges[:, :-1])
    keep_y = ~(edges[1:, :] | edges[:-1, :])
    n = keep_x.sum() + keep_y.sum()
    if int(n) == 0:
        return depth.sum() * 0.0
    return ((dx * keep_x).sum() + (dy * keep_y).sum()) / n


def isotropy(scales: torch.Tensor) -> torch.Tensor:
    """MonoGS isotropy: mean |s - mean(s)| over the axes of every Gaussian, scales [N, 3]."""
    if len(scales) == 0:
        return scales.sum() * 0.0
    return (scales - scales.mean(dim=1, keepdim=True)).abs().mean()


def scale_volume(scales: torch.Tensor) -> torch.Tensor:
    """Scaffold-GS volume regulariser: mean product of the scales, scales [N, 3]."""
    if len(scales) == 0:
        return scales.sum() * 0.0
    return scales.prod(dim=1).mean()


def psnr(pred: torch.Tensor, target: torch.Tensor) -> float:
    mse = float(((pred.detach().clamp(0, 1) - target) ** 2).mean())
    return 10.0 * math.log10(1.0 / max(mse, 1e-10))


def mapping_loss(out: RenderOutput, view: View, exposure: torch.Tensor, scales: torch.Tensor,
                 w: LossWeights) -> tuple[torch.Tensor, dict[str, float]]:
    """Total mapping loss of one view and its terms (floats, for logging)."""
    color = expose(out.color, exposure)
    terms = {"l1": l1(color, view.image)}
    if w.dssim:
        terms["dssim"] = dssim(color, view.image)
    if w.depth and view.depth is not None:
        terms["depth"] = depth_l1(out.depth, view.depth)
    if w.isotropy:
        terms["isotropy"] = isotropy(scales)
    if w.smooth:
        terms["smooth"] = edge_aware_smoothness(out.depth, view.edges)
    total = sum(getattr(w, k) * v for k, v in terms.items())
    figures = {k: float(v.detach()) for k, v in terms.items()}
    figures["psnr"] = psnr(color, view.image)
    return total, figures


def refine_loss(out: RenderOutput, view: View, exposure: torch.Tensor,
                scales: torch.Tensor) -> tuple[torch.Tensor, dict[str, float]]:
    """The reference's final colour refinement: 0.8 L1 + 0.2 (1 - SSIM) + 0.05 scale volume."""
    color = expose(out.color, exposure)
    terms = {"l1": l1(color, view.image), "dssim": dssim(color, view.image), "volume": scale_volume(scales)}
    total = 0.8 * terms["l1"] + 0.2 * terms["dssim"] + 0.05 * terms["volume"]
    return total, {**{k: float(v.detach()) for k, v in terms.items()}, "psnr": psnr(color, view.image)}
