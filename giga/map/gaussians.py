"""Plain explicit 3D Gaussians grown from depth: the MonoGS-style map of the paper's ablation.

Each keyframe adds a Gaussian per sampled depth pixel (1/``pixel_subsample`` of the valid pixels
at render size, as the hash map samples), coloured from the image, isotropic with a radius of half
the sample spacing at that depth (0.5 z sqrt(subsample) / f), opacity 0.5. There is no
deduplication, no pruning and no densification: the map grows with every keyframe, which is what
the ablation measures against the voxel map. Losses, the guarded optimiser and the PLY export are
those of both maps (``giga.map.base``). A loop correction moves each Gaussian by its keyframe's
correction; explicit Gaussians can follow the rotation and scale exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from giga.device import resolve_device
from giga.errors import ConfigError
from giga.map.base import SplatMap
from giga.map.expansion import keyframe_points
from giga.map.fitting import Decoded
from giga.map.frustum import frustum_visible
from giga.map.losses import LossWeights
from giga.map.ply import load_ply
from giga.map.views import View
from giga.renderer.quaternions import quat_multiply
from giga.settings import settings
from giga.types import Camera, Gaussians, Keyframe

__all__ = ["GaussianMap", "load_ply"]


@dataclass(frozen=True)
class GaussianLearningRates:
    """Adam's learning rate per parameter group (``map.lr``; MonoGS's)."""

    means: float = 0.0016  # the Gaussians' centres (metres per step)
    color: float = 0.0075  # their colour logits
    opacity: float = 0.02  # their opacity logits
    scaling: float = 0.007  # their log-scales
    rotation: float = 0.002  # their quaternions
    exposure: float = 0.001  # per-keyframe exposure (log gain, bias), the first keyframe's fixed


class GaussianMap(SplatMap):
    """Explicit Gaussians (means, log-scales, quaternions, opacity and colour logits) per keyframe."""

    STATE = ("params", "keyframes", "keyframe_ids", "_last_view")
    TRANSIENT = ("_views",)

    def __init__(
        self,
        render_width: int = 480,  # pixels of the mapped views; height in proportion, never wider than the frame
        pixel_subsample: int = 26,  # a Gaussian per 1 in this many valid depth pixels
        initial_opacity: float = 0.5,  # of a new Gaussian, in (0, 1)
        iterations: int = 100,  # optimiser steps per keyframe over the window
        loss: LossWeights = LossWeights(),  # weights of the mapping loss's terms (the reference's)
        lr: GaussianLearningRates = GaussianLearningRates(),  # Adam's learning rate per parameter group (MonoGS's)
        update_batch: int = 1 << 16,  # Gaussians per batch of a loop-closure update
        device: str = "auto",  # auto (CUDA when present, else the CPU), cpu or cuda[:N]
        seed: int = 0,  # seeds the pixels drawn for new Gaussians (with the keyframe id)
    ):
        if iterations < 0 or pixel_subsample < 1 or render_width < 16 or not 0 < initial_opacity < 1:
            raise ConfigError("map: iterations >= 0, pixel_subsample >= 1, render_width >= 16 and "
                              f"0 < initial_opacity < 1 are required, got {iterations}, {pixel_subsample}, "
                              f"{render_width}, {initial_opacity}")
        super().__init__(resolve_device(device), render_width, iterations, settings(LossWeights, loss, "map.loss"),
                         update_batch, seed)
        self.pixel_subsample, self.initial_opacity = int(pixel_subsample), float(initial_opacity)
        lr = settings(GaussianLearningRates, lr, "map.lr")
        f32 = dict(dtype=torch.float32, device=self.device)
        for name, width, rate in (("means", 3, lr.means), ("log_scales", 3, lr.scaling), ("quats", 4, lr.rotation),
                                  ("opacity", 1, lr.opacity), ("color", 3, lr.color)):
            self.params.add(name, torch.zeros(0, width, **f32), rate, "gaussian")
        self._add_keyframe_rows({"exposure": (2, lr.exposure)})

    def __len__(self) -> int:
        return len(self.keyframe_ids)

    def insert(self, keyframe: Keyframe) -> None:
        self.keyframes.register(keyframe)
        points = keyframe_points(keyframe, self.render_width, self.pixel_subsample, self.seed)
        if points is None:
            return
        view = self._views.view(keyframe)
        u, v = torch.as_tensor(points.pixels.T, device=self.device)
        color = view.image[v, u].clamp(0.01, 0.99)  # [n, 3]
        radius = 0.5 * points.spacing
        n = len(points.world)
        f32 = dict(dtype=torch.float32, device=self.device)
        self.params.append("means", torch.as_tensor(points.world, **f32))
        self.params.append("log_scales", torch.as_tensor(np.log(radius), **f32)[:, None].expand(n, 3))
        self.params.append("quats", torch.tensor([1.0, 0.0, 0.0, 0.0], **f32).expand(n, 4))
        logit = float(np.log(self.initial_opacity / (1.0 - self.initial_opacity)))
        self.params.append("opacity", torch.full((n, 1), logit, **f32))
        self.params.append("color", torch.logit(color))
        self.keyframe_ids = torch.cat([self.keyframe_ids, torch.full((n,), keyframe.id, dtype=torch.int64,
                                                                     device=self.device)])

    # -- decoding ----------------------------------------------------------------------------------
    def decode(self, idx: torch.Tensor) -> Gaussians:
        p = self.params
        return Gaussians(p["means"][idx], torch.nn.functional.normalize(p["quats"][idx], dim=1),
                         torch.exp(p["log_scales"][idx]), torch.sigmoid(p["opacity"][idx, 0]),
                         torch.sigmoid(p["color"][idx]))

    def select(self, camera: Camera) -> torch.Tensor:
        """Indices [n] of the Gaussians whose 3-sigma sphere meets the view frustum."""
        radius = 3.0 * torch.exp(self.params["log_scales"].detach()).amax(dim=1)
        return torch.nonzero(frustum_visible(self.params["means"].detach(), radius, camera)).squeeze(1)

    def _decode_view(self, view: View) -> Decoded:
        idx = self.select(view.camera)
        g = self.decode(idx)
        return Decoded(g, {"gaussian": idx, **self.keyframes.trainable_rows(view.keyframe_id)})

    def gaussians_for(self, camera: Camera) -> Gaussians:
        with torch.no_grad():
            g = self.decode(self.select(camera))
        self._last_view = {"n_gaussians_rendered": len(g)}
        return g

    def _is_empty(self) -> bool:
        return not len(self)

    # -- loop closure ------------------------------------------------------------------------------
    def _move(self, idx: torch.Tensor, T: torch.Tensor) -> None:
        """Explicit Gaussians follow a correction's rotation and scale exactly."""
        from kornia.geometry.conversions import rotation_matrix_to_quaternion

        A, t = T[:, :3, :3], T[:, :3, 3]
        scale = torch.linalg.det(A).abs().pow(1.0 / 3.0)  # [b]
        q = rotation_matrix_to_quaternion((A / scale[:, None, None]).float())  # [b, 4] wxyz
        p = self.params
        p.set_rows("means", idx, torch.einsum("bij,bj->bi", A, p["means"][idx].detach().double()) + t)
        p.set_rows("quats", idx, quat_multiply(q, p["quats"][idx].detach()))
        p.set_rows("log_scales", idx, p["log_scales"][idx].detach() + torch.log(scale).float()[:, None])

    # -- figures and export ------------------------------------------------------------------------
    def _sizes(self) -> dict[str, Any]:
        return {"n_gaussians": len(self)}

    def all_gaussians(self) -> Gaussians:
        with torch.no_grad():
            return self.decode(torch.arange(len(self), device=self.device))
