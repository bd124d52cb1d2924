"""The shared MLPs that turn an anchor into its k Gaussians (Scaffold-GS, as GigaSLAM uses them).

Input per anchor: feature (32) + view direction (3) + log(1 + distance) (1) + level in [0, 1] (1)
= 37; the reference feeds feature + direction + level (36), the paper feature + direction +
distance: both are given here. Colour also sees the keyframe's appearance embedding (64).
Opacity: tanh, Gaussians with opacity <= 0 are dropped. Covariance: 7 per Gaussian, scale =
anchor scale[3:] * sigmoid, quaternion normalised. Centre = anchor + offset * anchor scale[:3].
Colour: sigmoid(MLP), as in the paper. With ``base_color`` (giga's, not the paper's) a base colour
logit per Gaussian is added inside the sigmoid: started at the colours of the pixels the Gaussians
start on (``giga.map.hash_lod.patches``), with the MLP's output started near zero, a new anchor draws
its pixels at once instead of a grey that thousands of steps must correct, and the MLP learns
view- and appearance-dependent changes on top.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn


@dataclass(frozen=True)
class DecoderSettings:
    """An anchor's size and the decoder's (``map.decoder``)."""

    n_offsets: int = 24  # Gaussians per anchor
    feature_dim: int = 32  # length of an anchor's learnt feature, the MLPs' main input
    appearance_dim: int = 64  # per-keyframe appearance embedding (one row per keyframe: grows with the sequence)
    hidden_dim: int = 32  # width of the decoder MLPs
    initial_opacity: float = 0.1  # of a new anchor's Gaussians (the reference's)
    # true: a base colour per Gaussian under the MLP's (giga's, not the paper's; map=hash_lod_cpu has it)
    base_color: bool = False


def _mlp(n_in: int, hidden: int, n_out: int, final: nn.Module | None) -> nn.Sequential:
    layers: list[nn.Module] = [nn.Linear(n_in, hidden), nn.ReLU(inplace=True), nn.Linear(hidden, n_out)]
    return nn.Sequential(*layers, *([final] if final is not None else []))


class AnchorDecoder(nn.Module):
    """Opacity, covariance and colour MLPs shared by every anchor of every level."""

    def __init__(self, feature_dim: int = 32, n_offsets: int = 24, appearance_dim: int = 64, hidden: int = 32,
                 initial_opacity: float = 0.1, base_color: bool = False):
        super().__init__()
        n_in = feature_dim + 5
        self.k = n_offsets
        self.opacity = _mlp(n_in, hidden, n_offsets, nn.Tanh())
        self.covariance = _mlp(n_in, hidden, 7 * n_offsets, None)
        self.color = _mlp(n_in + appearance_dim, hidden, 3 * n_offsets, None)
        with torch.no_grad():  # new anchors start as faint blobs (the reference's opacity 0.1) ...
            self.opacity[2].weight.mul_(0.1)
            self.opacity[2].bias.fill_(math.atanh(initial_opacity))
            if base_color:  # ... in their base colour
                self.color[2].weight.mul_(0.1)
                self.color[2].bias.zero_()

    def forward(self, feature: torch.Tensor, direction: torch.Tensor, distance: torch.Tensor, level: torch.Tensor,
                appearance: torch.Tensor, base_color: torch.Tensor | None = None):
        """feature [N, F], direction [N, 3] unit, distance [N], level [N] in [0, 1], appearance [N, A],
        base colour logits [N, k, 3] or None -> opacity [N, k], scale factor [N, k, 3] in (0, 1),
        quaternion [N, k, 4] unit (wxyz), colour [N, k, 3]."""
        x = torch.cat([feature, direction, torch.log1p(distance)[:, None], level[:, None]], dim=1)  # [N, F+5]
        opacity = self.opacity(x)
        cov = self.covariance(x).view(-1, self.k, 7)
        logits = self.color(torch.cat([x, appearance], dim=1)).view(-1, self.k, 3)
        color = torch.sigmoid(logits if base_color is None else logits + base_color)
        return opacity, torch.sigmoid(cov[..., :3]), nn.functional.normalize(cov[..., 3:], dim=-1), color
