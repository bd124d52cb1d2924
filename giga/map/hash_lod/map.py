"""GigaSLAM's map: sparse voxel anchors on several levels of detail, deduplicated by spatial hashing.

Each level l has a voxel size eps_l and a camera-distance band; a keyframe adds anchors at level l
only from its points inside that band (5 % slack), one per voxel not yet in the level's hash table.
An anchor holds a feature, 6 log-scales (3 for its offsets, 3 bounding its Gaussians' scales), k
offsets, its level and the keyframe that created it; shared MLPs (``AnchorDecoder``) decode it into
k Gaussians for a view. A view decodes only the anchors its LoD mask selects (``giga.map.hash_lod.lod``),
and renders only the Gaussians whose opacity reaches the rasterisers' 1/255 (weaker ones change no
pixel and get no gradient, so dropping them is exact; Scaffold-GS drops opacity <= 0). A new
anchor starts as the reference's: zero offsets and feature, the voxel size as its scales. With
``insertion.patch_offsets`` (giga's) its k Gaussians start on the k pixels around the pixel that
made it (``giga.map.hash_lod.patches``; in their colours with ``decoder.base_color``), each about as wide
as the gap between those pixels; the offset scale is then the spacing of the drawn points (the voxel
size where that is larger), as Scaffold-GS sizes anchors by their neighbours' distance. With
``insertion.coverage_alpha`` > 0 a keyframe adds points only where the map, rendered from it, is
thinner than that alpha or lies behind the point (MonoGS's silhouette rule): the paper adds every
new voxel, and since a voxel is finer than the drawn points' spacing, each keyframe would cover
again what the map already draws. Both choices, and the points a keyframe proposes, are the
insertion strategy's (``giga.map.hash_lod.insertion``). The render
uses the renderer of the last ``optimize`` call (the interface's ``insert`` takes none).
Appearance embeddings and exposures are rows per keyframe, appended as keyframes arrive, so there is
no fixed-size table to overflow on long sequences.

After a loop correction each anchor moves with the correction T = T_new T_old^-1 of its keyframe,
in batches; its offsets and scales follow T's rotation and scale as well (the reference moves only
the anchor point, which distorts an anchor's Gaussians under a Sim(3) correction). Anchors are not
snapped to voxel centres (that would move them by up to half a coarse voxel); the hash tables are
rebuilt from their new voxels, and of the anchors of one level that now share a voxel only the one
optimised most often stays, whole with its Adam state: averaging them would mix offsets and colours
learnt from different views, exactly what a correct loop brings together; the reference keeps both.

With ``pages.resident_anchors`` (not the paper's: it keeps every anchor in memory) a long drive's map
stays that size in memory: beyond it, the anchors farther than ``pages.distance`` from every camera
at work go to disk (``giga.map.hash_lod.pages``), and come back, with the loop corrections made
meanwhile, once a camera is within half that distance of them. Pages move only where no step is
in flight (before an insert, an optimisation, each refinement view, a render for a camera); an
optimisation follows its newest keyframe, and leaves out the window's older keyframes whose part
of the map is on disk.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from giga.device import resolve_device
from giga.errors import ComponentUnavailable, ConfigError
from giga.interfaces import Renderer
from giga.map.base import SplatMap
from giga.map.fitting import Decoded
from giga.map.frustum import frustum_visible
from giga.map.hash_lod.decoders import AnchorDecoder, DecoderSettings
from giga.map.hash_lod.insertion import AnchorStart, Insertion, level_of_points
from giga.map.hash_lod.lod import LevelsOfDetail, lod_mask
from giga.map.hash_lod.pages import AnchorPages, Paging
from giga.map.hash_lod.spatial_hash import VoxelHashTable
from giga.map.losses import LossWeights
from giga.map.ply import load_ply
from giga.map.views import View
from giga.renderer.inputs import ALPHA_MIN
from giga.settings import settings
from giga.types import Camera, Gaussians, Keyframe, PoseUpdates

log = logging.getLogger("giga")

__all__ = ["HashLoDMap", "load_ply"]

# Pages: anchors leave beyond pages.distance, one page per cell of that width, and a page comes back
# when a camera is within half of it of one of its points: what just left does not come straight back.
PAGE_CELL, PAGE_BACK = 1.0, 0.5
PAGE_LOW_WATER = 0.6  # over budget, anchors go out until this share of it is left (not one page a keyframe) ...
PAGE_MIN_SHARE = 0.1  # ... and only when at least this share of it can go (else memory is rewritten for a few)


@dataclass(frozen=True)
class AnchorLearningRates:
    """Adam's learning rate per parameter group (``map.lr``, the reference's); the offsets' decays."""

    offset: float = 0.01  # the anchors' offsets; decays exponentially to offset_final over offset_steps steps
    offset_final: float = 1e-4  # the offsets' rate after the decay
    offset_steps: int = 30_000  # optimiser steps of the decay (counted over the whole run), then offset_final
    feature: float = 0.0075  # the anchors' features
    scaling: float = 0.007  # the anchors' 6 log-scales (3 of their offsets, 3 bounding their Gaussians' scales)
    mlp_opacity: float = 0.002  # the opacity MLP's weights
    mlp_covariance: float = 0.004  # the covariance (scale and rotation) MLP's weights
    mlp_color: float = 0.008  # the colour MLP's weights
    appearance: float = 0.05  # the per-keyframe appearance embeddings
    base_color: float = 0.01  # per-Gaussian base colour logits, with decoder.base_color (giga's)
    exposure: float = 0.01  # per-keyframe exposure (log gain, bias), the first keyframe's fixed


class HashLoDMap(SplatMap):
    """Hierarchical hash level-of-detail Gaussian map (GigaSLAM; one level is Scaffold-GS-like)."""

    STATE = ("params", "keyframes", "positions", "levels", "keyframe_ids", "_tables", "_last_view", "_pages")
    TRANSIENT = ("decoder", "_views", "_renderer")  # the decoder's weights are dense entries of params

    def __init__(
        self,
        lod: LevelsOfDetail = LevelsOfDetail(),  # the levels: a voxel size each, and the camera distances between
        decoder: DecoderSettings = DecoderSettings(),  # an anchor's size and the MLPs that decode it into Gaussians
        insertion: Insertion = Insertion(),  # where a keyframe adds anchors
        loss: LossWeights = LossWeights(),  # weights of the mapping loss's terms (the reference's)
        lr: AnchorLearningRates = AnchorLearningRates(),  # Adam's learning rate per parameter group (the reference's)
        pages: Paging = Paging(),  # a budget of anchors in memory, the rest on disk (not the paper's: off by default)
        render_width: int = 480,  # pixels of the mapped views; height in proportion, never wider than the frame
        iterations: int = 100,  # optimiser steps per keyframe over the window
        # after the sequence: steps of colour refinement (the reference refines at the end), one random
        # keyframe each; 0: off
        refine_iterations: int = 1000,
        update_batch: int = 1 << 16,  # anchors per batch of a loop-closure update and of the export
        threads: int | None = None,  # torch and CPU-rasteriser threads while mapping (None: leave them as they are)
        # without CUDA, build this map option instead and say so (map=hash_lod names hash_lod_cpu, the CPU
        # budget); None: run as asked, the paper's budget on the CPU
        cpu_fallback: str | None = None,
        device: str = "auto",  # auto (CUDA when present, else the CPU), cpu or cuda[:N]
        # seeds the decoder's initial weights, the pixels drawn for new anchors and the refinement's keyframes
        seed: int = 0,
    ):
        device = resolve_device(device)
        if cpu_fallback and device.type == "cpu":
            raise ComponentUnavailable(
                f"{iterations} steps per keyframe over a window of views take minutes per keyframe without CUDA; "
                f"the CPU budget keeps the map.* settings given, map.cpu_fallback=null runs this one on the CPU",
                fallback=cpu_fallback)
        lod, decoder = settings(LevelsOfDetail, lod, "map.lod"), settings(DecoderSettings, decoder, "map.decoder")
        self.insertion = settings(Insertion, insertion, "map.insertion")
        self.lr, self.paging = settings(AnchorLearningRates, lr, "map.lr"), settings(Paging, pages, "map.pages")
        weights = settings(LossWeights, loss, "map.loss")
        if iterations < 0 or refine_iterations < 0 or render_width < 16:
            raise ConfigError("map: iterations >= 0, refine_iterations >= 0 and render_width >= 16 are required, "
                              f"got {iterations}, {refine_iterations}, {render_width}")
        super().__init__(device, render_width, iterations, weights, update_batch, seed)
        self.voxel_sizes, self.bands = lod.used()
        self.band_slack = lod.band_slack
        self.k, self.feature_dim = decoder.n_offsets, decoder.feature_dim
        self._renderer: Renderer | None = None  # the last optimize call's, for insertion.coverage_alpha
        self.refine_iterations = int(refine_iterations)
        self._pages = AnchorPages()
        self.threads = threads
        self._bands_t = torch.tensor(self.bands, dtype=torch.float32, device=self.device)
        with torch.random.fork_rng(devices=[]):  # seeded decoder weights, the global generator untouched
            torch.manual_seed(seed)
            net = AnchorDecoder(decoder.feature_dim, decoder.n_offsets, decoder.appearance_dim, decoder.hidden_dim,
                                decoder.initial_opacity, decoder.base_color)
        self.decoder = net.to(self.device)
        f32 = dict(dtype=torch.float32, device=self.device)
        lr = self.lr
        self.params.add("offset", torch.zeros(0, self.k, 3, **f32), lr.offset, "anchor")
        self.params.add("feature", torch.zeros(0, self.feature_dim, **f32), lr.feature, "anchor")
        self.params.add("scaling", torch.zeros(0, 6, **f32), lr.scaling, "anchor")
        self.base_color = decoder.base_color
        if self.base_color:
            self.params.add("base_color", torch.zeros(0, self.k, 3, **f32), lr.base_color, "anchor")  # logits
        for part, rate in (("opacity", lr.mlp_opacity), ("covariance", lr.mlp_covariance), ("color", lr.mlp_color)):
            for name, p in getattr(self.decoder, part).named_parameters():
                self.params.add(f"mlp_{part}.{name}", p, rate)
        self._add_keyframe_rows({"appearance": (decoder.appearance_dim, lr.appearance), "exposure": (2, lr.exposure)})
        self.positions = torch.zeros(0, 3, **f32)  # [N, 3] anchor points (fixed, not optimised)
        self.levels = torch.zeros(0, dtype=torch.int64, device=self.device)  # [N]
        self._tables = [VoxelHashTable() for _ in self.voxel_sizes]

    # -- growth ------------------------------------------------------------------------------------
    def insert(self, keyframe: Keyframe) -> None:
        self.keyframes.register(keyframe)
        self._fit_budget(keyframe.pose[None, :3, 3])
        ins = self.insertion
        points = ins.propose(keyframe, self.render_width, self.seed)
        if points is None:
            return
        view = self._views.view(keyframe)
        if ins.tests_coverage and self._renderer is not None and len(self.positions):
            with torch.no_grad():
                out = self._renderer.render(self._decode_view(view).gaussians, view.camera)
            points = points.take(ins.uncovered(points, out.alpha.cpu().numpy(), out.depth.cpu().numpy()))
        image = view.image.cpu().numpy() if ins.patch_offsets else None  # the patches' colours
        distance = np.linalg.norm(points.world - keyframe.pose[:3, 3], axis=1)
        for level, take in enumerate(level_of_points(distance, np.asarray(self.bands), self.band_slack)):
            eps = self.voxel_sizes[level]
            coords = np.floor(points.world[take] / eps).astype(np.int64)
            if not len(coords):
                continue
            _, is_new = self._tables[level].insert(coords)
            new, centres = np.flatnonzero(take)[is_new], (coords[is_new] + 0.5) * eps
            if len(new):
                start = ins.start(points, new, centres, eps, self.k, keyframe, image)
                self._add_anchors(centres, level, keyframe.id, start)

    def _add_anchors(self, centres: np.ndarray, level: int, keyframe_id: int,
                     start: AnchorStart = AnchorStart()) -> None:
        """Anchors at ``centres`` [n, 3] of ``level``, started as ``start`` says (by default at the
        voxel size, with zero offsets and grey base colours)."""
        n = len(centres)
        f32 = dict(dtype=torch.float32, device=self.device)
        log_scale = np.full((n, 6), np.log(self.voxel_sizes[level])) if start.log_scale is None else start.log_scale
        offsets = np.zeros((n, self.k, 3)) if start.offsets is None else start.offsets
        colors = np.full((n, self.k, 3), 0.5) if start.colors is None else start.colors
        self.positions = torch.cat([self.positions, torch.as_tensor(centres, **f32)])
        self.levels = torch.cat([self.levels, torch.full((n,), level, dtype=torch.int64, device=self.device)])
        self.keyframe_ids = torch.cat([self.keyframe_ids,
                                       torch.full((n,), keyframe_id, dtype=torch.int64, device=self.device)])
        self.params.append("offset", torch.as_tensor(offsets, **f32))
        self.params.append("feature", torch.zeros(n, self.feature_dim, **f32))
        self.params.append("scaling", torch.as_tensor(log_scale, **f32))
        if self.base_color:
            self.params.append("base_color", torch.logit(torch.as_tensor(colors, **f32).clamp(0.01, 0.99)))

    # -- decoding ----------------------------------------------------------------------------------
    def _radius(self, idx: torch.Tensor) -> torch.Tensor:
        """[n] radius around each anchor that holds all its Gaussians' 3-sigma ellipsoids."""
        s = torch.exp(self.params["scaling"][idx].detach())  # [n, 6]
        reach = (self.params["offset"][idx].detach() * s[:, None, :3]).norm(dim=-1).amax(dim=1)  # [n]
        return reach + 3.0 * s[:, 3:].amax(dim=1)

    def select(self, camera: Camera) -> torch.Tensor:
        """Anchor indices [n] the paper's LoD mask picks for ``camera``: distance band matches the
        anchor's level, and the anchor is in the frustum."""
        centre = torch.as_tensor(camera.world_T_cam[:3, 3], dtype=torch.float32, device=self.device)
        distance = (self.positions - centre).norm(dim=1)
        idx = torch.nonzero(lod_mask(distance, self.levels, self._bands_t)).squeeze(1)
        return idx[frustum_visible(self.positions[idx], self._radius(idx), camera)]

    def decode(self, idx: torch.Tensor, centre: torch.Tensor, appearance: torch.Tensor) -> Gaussians:
        """The Gaussians (at most n k: opacity < 1/255 is dropped) of anchors ``idx`` [n] seen from
        ``centre`` ([3] or [n, 3]) with ``appearance`` ([A] or [n, A])."""
        pos = self.positions[idx]  # [n, 3]
        delta = pos - centre
        distance = delta.norm(dim=1).clamp_min(1e-6)
        level = self.levels[idx].float() / max(len(self.voxel_sizes) - 1, 1)
        appearance = appearance.expand(len(idx), -1)
        opacity, factor, quats, colors = self.decoder(self.params["feature"][idx], delta / distance[:, None],
                                                      distance, level, appearance,
                                                      self.params["base_color"][idx] if self.base_color else None)
        s = torch.exp(self.params["scaling"][idx])  # [n, 6]
        means = pos[:, None] + self.params["offset"][idx] * s[:, None, :3]  # [n, k, 3]
        scales = s[:, None, 3:] * factor  # [n, k, 3]
        keep = opacity >= ALPHA_MIN  # [n, k]: weaker ones draw nothing (rasterize_torch.alpha)
        return Gaussians(means[keep], quats[keep], scales[keep], opacity[keep], colors[keep])

    def _decode_view(self, view: View) -> Decoded:
        idx = self.select(view.camera)
        row = self.keyframes.row(view.keyframe_id)
        centre = torch.as_tensor(view.camera.world_T_cam[:3, 3], dtype=torch.float32, device=self.device)
        gaussians = self.decode(idx, centre, self.params["appearance"][row])
        return Decoded(gaussians, {"anchor": idx, **self.keyframes.trainable_rows(view.keyframe_id)})

    def gaussians_for(self, camera: Camera) -> Gaussians:
        self._fit_budget(camera.world_T_cam[None, :3, 3])
        with torch.no_grad():
            idx = self.select(camera)
            row = self.keyframes.nearest(camera.world_T_cam[:3, 3])
            centre = torch.as_tensor(camera.world_T_cam[:3, 3], dtype=torch.float32, device=self.device)
            appearance = (self.params["appearance"][row] if row is not None
                          else torch.zeros(self.params["appearance"].shape[1], device=self.device))
            gaussians = self.decode(idx, centre, appearance)
        self._last_view = {
            "frustum_anchors": torch.bincount(self.levels[idx], minlength=len(self.voxel_sizes)).tolist(),
            "n_gaussians_rendered": len(gaussians),
        }
        return gaussians

    # -- optimisation ------------------------------------------------------------------------------
    def _is_empty(self) -> bool:
        return not len(self.positions)

    def _before_step(self) -> None:
        """The offsets' learning rate decays exponentially over ``lr.offset_steps`` steps."""
        lr = self.lr
        frac = min(self.params.n_steps / max(lr.offset_steps, 1), 1.0)
        self.params.set_lr("offset", lr.offset * (lr.offset_final / lr.offset) ** frac)

    def optimize(self, keyframes: Sequence[Keyframe], renderer: Renderer) -> dict[str, Any]:
        self._renderer = renderer
        return super().optimize(keyframes, renderer)

    def _training_views(self, keyframes: Sequence[Keyframe], views: list[View]) -> list[View]:
        return views if self.paging.resident_anchors is None else self._views_in_memory(keyframes, views)

    def _bring_in(self, keyframe: Keyframe) -> None:
        self._fit_budget(keyframe.pose[None, :3, 3])

    # -- loop closure ------------------------------------------------------------------------------
    def apply_pose_updates(self, updates: PoseUpdates) -> None:
        super().apply_pose_updates(updates)
        if len(self._pages):  # anchors on disk: their points now, the anchors when they come back
            self._pages.follow(np.asarray(updates.keyframe_ids), updates.corrections())
        self._revoxelise()

    def _move(self, idx: torch.Tensor, T: torch.Tensor) -> None:
        """p <- T p for anchors ``idx`` [b] (T [b, 4, 4]); offsets rotate with T, scales grow with it."""
        A, t = T[:, :3, :3], T[:, :3, 3]
        scale = torch.linalg.det(A).abs().pow(1.0 / 3.0)  # [b]
        R = A / scale[:, None, None]
        pos = self.positions[idx].double()
        self.positions[idx] = (torch.einsum("bij,bj->bi", A, pos) + t).float()
        log_s = self.params["scaling"][idx].detach()  # [b, 6]
        s = torch.exp(log_s[:, :3]).double()[:, None]  # [b, 1, 3]
        offset = self.params["offset"][idx].detach().double() * s  # [b, k, 3] metres
        offset = torch.einsum("bij,bkj->bki", R, offset) / s
        self.params.set_rows("scaling", idx, log_s + torch.log(scale).float()[:, None])
        self.params.set_rows("offset", idx, offset)

    def _revoxelise(self) -> None:
        """Rebuild every level's hash table from the anchors' voxels; of anchors sharing one, keep one."""
        group = torch.empty(len(self.positions), dtype=torch.int64, device=self.device)
        self._tables, n_groups = [], 0
        for level, eps in enumerate(self.voxel_sizes):
            idx = torch.nonzero(self.levels == level).squeeze(1)
            table = VoxelHashTable(max(16, 2 * len(idx)))
            coords = np.floor(self.positions[idx].double().cpu().numpy() / eps).astype(np.int64)
            ids, _ = table.insert(coords)
            group[idx] = torch.as_tensor(ids, device=self.device) + n_groups
            n_groups += len(table)
            table.insert(self._pages.voxels(level, eps))  # taken by anchors on disk
            self._tables.append(table)
        if n_groups < len(self.positions):
            self._keep_rows(self._best_observed(group))

    def _best_observed(self, group: torch.Tensor) -> torch.Tensor:
        """Of each group of anchors sharing a voxel, the row of the one optimised most often (its Adam
        steps; on a tie the oldest keyframe's), ascending: kept whole, with its state, instead of a mix
        of anchors learnt from different views."""
        steps = self.params.steps("feature").cpu().numpy()
        made, g = self.keyframe_ids.cpu().numpy(), group.cpu().numpy()
        order = np.lexsort((np.arange(len(g)), made, -steps, g))
        first = np.r_[True, g[order][1:] != g[order][:-1]]
        return torch.as_tensor(np.sort(order[first]), device=self.device)

    # -- figures and export ------------------------------------------------------------------------
    def _sizes(self) -> dict[str, Any]:
        return {
            "n_anchors": len(self.positions) + self._pages.n_anchors,
            "n_anchors_per_level": torch.bincount(self.levels, minlength=len(self.voxel_sizes)).tolist(),  # in memory
            **({"n_anchors_on_disk": self._pages.n_anchors} if self.paging.resident_anchors is not None else {}),
        }

    def all_gaussians(self) -> Gaussians:
        """Every anchor decoded from its creating keyframe's current camera centre, with that
        keyframe's appearance: the view each anchor was made (and first optimised) from."""
        parts = []
        with torch.no_grad():
            for start in range(0, len(self.positions), self.update_batch):
                idx = torch.arange(start, min(start + self.update_batch, len(self.positions)), device=self.device)
                parts.append(self._decode_as_made(idx))
            for key in self._pages.keys():  # one page in memory at a time; on disk it stays as it was
                first = len(self.positions)
                self._page_in(self._pages.read(key, remove=False))
                parts.append(self._decode_as_made(torch.arange(first, len(self.positions), device=self.device)))
                self._keep_rows(torch.arange(first, device=self.device))
        if not parts:
            empty = torch.zeros(0, 3, device=self.device)
            return Gaussians(empty, torch.zeros(0, 4, device=self.device), empty, torch.zeros(0, device=self.device),
                             empty)
        return Gaussians(*(torch.cat([getattr(p, f) for p in parts]) for f in
                           ("means", "quats", "scales", "opacities", "colors")))

    def _decode_as_made(self, idx: torch.Tensor) -> Gaussians:
        rows = self.keyframes.rows(self.keyframe_ids[idx])
        return self.decode(idx, self.keyframes.centres[rows], self.params["appearance"][rows])

    def keep_files_in(self, folder: Path) -> None:
        self._pages.use_folder(folder)

    def close(self) -> None:
        self._pages.close()

    def state_dict(self) -> dict[str, Any]:
        # the pages as their own state: decoding a whole AnchorPages first would copy every page
        return {**super().state_dict(), "_pages": self._pages.state_dict()}

    # -- anchors in memory and on disk -------------------------------------------------------------
    def _views_in_memory(self, keyframes: Sequence[Keyframe], views: list[View]) -> list[View]:
        """The window's views whose part of the map is in memory, once memory holds the newest one's.

        An older window keyframe whose region is on disk is left out of the step rather than brought
        back: the random older keyframes of each window would otherwise fetch their regions and send
        them out again at every keyframe, and a view trained with part of its map missing would
        pull what is there over the pixels of what is not.
        """
        newest = max(keyframes, key=lambda kf: kf.id)
        self._fit_budget(newest.pose[None, :3, 3])
        radius = PAGE_BACK * self.paging.distance
        return [view for kf, view in zip(keyframes, views, strict=True)
                if kf is newest or not self._pages.near(kf.pose[None, :3, 3], radius)]

    def _fit_budget(self, centres: np.ndarray) -> None:
        """Where no step is in flight: the pages near ``centres`` [m, 3] (the cameras about to be
        used) back into memory; then, over ``pages.resident_anchors``, the anchors farthest from them out."""
        if self.paging.resident_anchors is None:
            return
        for key in self._pages.near(centres, PAGE_BACK * self.paging.distance):
            self._page_in(self._pages.read(key))  # its voxels never left the tables: nothing to rebuild
        excess = len(self.positions) - int(PAGE_LOW_WATER * self.paging.resident_anchors)
        if len(self.positions) <= self.paging.resident_anchors or excess <= 0:
            return
        c = torch.as_tensor(centres, dtype=torch.float32, device=self.device)
        distance = torch.cdist(self.positions, c).amin(dim=1)  # [N] to the nearest camera
        far = torch.nonzero(distance > self.paging.distance).squeeze(1)
        out = far[torch.argsort(distance[far], descending=True)[:excess]]
        if len(out) < PAGE_MIN_SHARE * self.paging.resident_anchors:
            return  # (nearly) everything is near the cameras at work: the budget gives way
        cells = torch.floor(self.positions[out] / (PAGE_CELL * self.paging.distance)).to(torch.int64)
        _, cell = torch.unique(cells, dim=0, return_inverse=True)
        self._page_out(out, cell)  # their voxels stay taken in the tables

    def _page_out(self, idx: torch.Tensor, cell: torch.Tensor) -> None:
        """Anchors ``idx`` to disk, one page per distinct ``cell`` [n]."""
        for c in torch.unique(cell):
            rows = idx[cell == c]
            positions, levels, made = self.positions[rows], self.levels[rows], self.keyframe_ids[rows]
            content = {"positions": positions, "levels": levels, "keyframe_ids": made}
            made_by = torch.unique(made)
            content["pose_ids"] = made_by
            content["poses"] = torch.as_tensor(np.stack([self.keyframes.poses[int(k)] for k in made_by.tolist()]))
            for name, (value, m, v, t) in self.params.take("anchor", rows).items():
                content.update({f"{name}/value": value, f"{name}/m": m, f"{name}/v": v, f"{name}/t": t})
            self._pages.write(content, positions.double().cpu().numpy(), levels.cpu().numpy(), made.cpu().numpy())
        keep = torch.ones(len(self.positions), dtype=torch.bool, device=self.device)
        keep[idx] = False
        self._keep_rows(torch.nonzero(keep).squeeze(1))

    def _keep_rows(self, kept: torch.Tensor) -> None:
        self.params.keep("anchor", kept)
        self.positions, self.levels, self.keyframe_ids = (x[kept] for x in (self.positions, self.levels,
                                                                            self.keyframe_ids))

    def _page_in(self, content: dict[str, torch.Tensor]) -> None:
        """A page's anchors appended to memory, moved by the corrections of their keyframes since."""
        first = len(self.positions)
        self.positions = torch.cat([self.positions, content["positions"].to(self.device)])
        self.levels = torch.cat([self.levels, content["levels"].to(self.device)])
        self.keyframe_ids = torch.cat([self.keyframe_ids, content["keyframe_ids"].to(self.device)])
        for name in self.params.names("anchor"):
            self.params.append(name, content[f"{name}/value"],
                               tuple(content[f"{name}/{k}"].to(self.device) for k in "mvt"))
        then = content["poses"].numpy()  # [u, 4, 4] its keyframes' poses when it left
        now = np.stack([self.keyframes.poses[int(k)] for k in content["pose_ids"].tolist()])
        correction = torch.as_tensor(now @ np.linalg.inv(then), device=self.device)
        moved = torch.as_tensor((now != then).any(axis=(1, 2)), device=self.device)  # unmoved stay exactly
        if bool(moved.any()):
            rows = torch.arange(first, len(self.positions), device=self.device)
            which = torch.searchsorted(content["pose_ids"].to(self.device), content["keyframe_ids"].to(self.device))
            rows, which = rows[moved[which]], which[moved[which]]  # pose_ids: torch.unique's, sorted
            self._move(rows, correction[which])
