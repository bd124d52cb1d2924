"""What both Gaussian maps share: parameters with their Adam state, per-keyframe rows, the view
cache, the mapping and refinement losses and steps, pose updates in batches, figures, the PLY export.

A map supplies what is its own: how a view selects and decodes its Gaussians (``_decode_view``,
``gaussians_for``, ``all_gaussians``), how what a keyframe created follows that keyframe's correction
(``_move``), whether it holds anything yet (``_is_empty``) and its size figures (``_sizes``). The hooks
``_training_views``, ``_before_step`` and ``_bring_in`` are where the hash map pages anchors in and
out and decays its offsets' learning rate.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch

from giga.checkpoint import Stateful
from giga.interfaces import MapRepresentation, Renderer
from giga.map.fitting import Decoded, fit, torch_threads
from giga.map.keyframes import KeyframeRows, corrected_batches
from giga.map.losses import LossWeights, mapping_loss, refine_loss
from giga.map.params import ParamSet
from giga.map.ply import save_ply
from giga.map.views import View, ViewCache
from giga.types import Gaussians, Keyframe, PoseUpdates

log = logging.getLogger(__name__)


class SplatMap(MapRepresentation, Stateful):
    """A Gaussian map optimised against its keyframes' views (the base of ``gaussians`` and ``hash_lod``)."""

    threads: int | None = None  # torch threads during a step (None: torch's own)
    refine_iterations: int = 0  # final refinement steps (0: none)
    _before_step: Callable[[], None] | None = None  # called before every optimiser step

    def __init__(self, device: torch.device, render_width: int, iterations: int, weights: LossWeights,
                 update_batch: int, seed: int):
        self.device = device
        self.render_width, self.iterations, self.weights = int(render_width), int(iterations), weights
        self.update_batch, self.seed = int(update_batch), int(seed)
        self.params = ParamSet()
        self.keyframe_ids = torch.zeros(0, dtype=torch.int64, device=device)  # [N] the keyframe that made each
        self._views = ViewCache(self.render_width, device)
        self._last_view: dict[str, Any] = {}  # figures of the last view rendered for a camera

    def _add_keyframe_rows(self, rows: dict[str, tuple[int, float]]) -> None:
        """Per-keyframe parameters (name -> (width, learning rate)), once the map's own are added."""
        self.keyframes = KeyframeRows(self.params, rows, self.device)

    # -- what a map supplies -------------------------------------------------------------------------
    def _decode_view(self, view: View) -> Decoded:
        raise NotImplementedError

    def _move(self, idx: torch.Tensor, T: torch.Tensor) -> None:
        """Apply the corrections T [b, 4, 4] (Sim(3)) to the primitives ``idx`` [b]."""
        raise NotImplementedError

    def _is_empty(self) -> bool:
        raise NotImplementedError

    def _sizes(self) -> dict[str, Any]:
        raise NotImplementedError

    def all_gaussians(self) -> Gaussians:
        """Every Gaussian of the map, for the export."""
        raise NotImplementedError

    def _training_views(self, keyframes: Sequence[Keyframe], views: list[View]) -> list[View]:
        return views

    def _bring_in(self, keyframe: Keyframe) -> None:
        """Before a refinement step on ``keyframe``'s view: make its part of the map available."""

    # -- optimisation ------------------------------------------------------------------------------
    def _exposure(self, view: View) -> torch.Tensor:
        return self.params["exposure"][self.keyframes.row(view.keyframe_id)]

    def _loss(self, out, view: View, decoded: Decoded):
        return mapping_loss(out, view, self._exposure(view), decoded.gaussians.scales, self.weights)

    def _refine_loss(self, out, view: View, decoded: Decoded):
        return refine_loss(out, view, self._exposure(view), decoded.gaussians.scales)

    def optimize(self, keyframes: Sequence[Keyframe], renderer: Renderer) -> dict[str, Any]:
        views = [self._views.view(self.keyframes.register(kf)) for kf in keyframes]
        if views:
            views = self._training_views(keyframes, views)
        if self._is_empty() or not views:
            return {"iterations": 0, "rolled_back": 0}
        with torch_threads(self.threads):
            return fit(lambda i: views, self._decode_view, self._loss, renderer, self.params, self.iterations,
                       self._before_step)

    def refine(self, keyframes: Sequence[Keyframe], renderer: Renderer) -> dict[str, Any]:
        """Final colour refinement (the reference's, after the sequence): ``refine_iterations`` steps,
        one random keyframe of ``keyframes`` each, 0.8 L1 + 0.2 (1 - SSIM) + 0.05 scale volume."""
        iterations = self.refine_iterations
        if self._is_empty() or not len(keyframes) or not iterations:
            return {}
        rng = np.random.default_rng([self.seed, self.params.n_steps])
        log.info("final refinement of the map: %d steps, one of its %d keyframes each", iterations, len(keyframes))

        def batch(i: int) -> list[View]:  # one keyframe at a time: a long run's keyframes never all in memory
            kf = self.keyframes.register(keyframes[int(rng.integers(len(keyframes)))])
            self._bring_in(kf)
            return [self._views.view(kf)]

        with torch_threads(self.threads):
            return fit(batch, self._decode_view, self._refine_loss, renderer, self.params, iterations,
                       self._before_step, progress="final refinement")

    # -- loop closure ------------------------------------------------------------------------------
    def apply_pose_updates(self, updates: PoseUpdates) -> None:
        self.keyframes.follow(updates)
        for idx, T in corrected_batches(updates, self.keyframe_ids, self.update_batch):
            self._move(idx, T)

    # -- figures and export ------------------------------------------------------------------------
    def stats(self) -> dict[str, Any]:
        return {**self._sizes(), "n_keyframes": len(self.keyframes), **self._last_view}

    def save(self, path: str) -> None:
        """A 3DGS PLY of ``all_gaussians()`` (read it back with ``giga.map.ply.load_ply``)."""
        save_ply(path, self.all_gaussians())
