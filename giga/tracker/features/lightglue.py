"""What the learned backends share: kornia's LightGlue from a local file, images as tensors, matching.

``kornia.feature.LightGlue("disk")`` always goes through kornia's downloader. Building it with
``features=None`` and the preset's architecture, then loading the state dict with the key renaming
kornia applies, gives the same network offline and writes nothing into the user's hub cache.
"""

from __future__ import annotations

import re
from contextlib import nullcontext
from pathlib import Path

import numpy as np
import torch

from giga.errors import ConfigError
from giga.frame_cache import cache_key, file_digest
from giga.tracker.features.base import FeatureBackend, Features, empty_matches
from giga.tracker.features.cache import FeatureCache
from giga.tracker.features.resize import downscale, to_original

_OLD_LAYER = re.compile(r"^(self_attn|cross_attn)\.(\d+)\.")  # cvg/LightGlue's names -> kornia's


def load_lightglue(preset: str, path: Path, device: torch.device, **conf) -> torch.nn.Module:
    """kornia's LightGlue with the architecture of ``preset`` ("disk", "xfeat") and the weights in ``path``."""
    from kornia.feature import LightGlue

    architecture = {k: v for k, v in LightGlue.features[preset].items() if k != "weights"}
    model = LightGlue(None, **{**architecture, **conf})
    state = torch.load(path, map_location="cpu", weights_only=True)
    # LighterGlue's file also holds its XFeat under "extractor."; its matcher is under "matcher."
    state = {_OLD_LAYER.sub(r"transformers.\2.\1.", k.removeprefix("matcher.")): v
             for k, v in state.items() if not k.startswith("extractor.")}
    missing = set(model.load_state_dict(state, strict=False).missing_keys) & dict(model.named_parameters()).keys()
    if missing:
        raise ConfigError(f"{path} is not a LightGlue checkpoint for {preset!r} features: it lacks "
                          f"{len(missing)} parameters such as {sorted(missing)[0]}")
    return model.eval().to(device)


def image_tensor(image: np.ndarray, device: torch.device) -> torch.Tensor:
    """[1, 3, H, W] float32 in [0, 1] on ``device`` from an [H, W, 3] uint8 RGB image (uploaded as uint8)."""
    x = torch.from_numpy(np.ascontiguousarray(image)).to(device)
    return x.permute(2, 0, 1)[None].float().div_(255)


def use_mixed_precision(setting: bool | str, device: torch.device) -> bool:
    """``auto``: bfloat16 where it is fast, CPUs with AMX; elsewhere float32 (CUDA runs LightGlue's
    attention in float16 anyway). ``true`` forces it (float16 on CUDA), ``false`` never."""
    if setting == "auto":
        return device.type == "cpu" and getattr(torch.cpu, "_is_amx_tile_supported", lambda: False)()
    if isinstance(setting, bool):
        return setting
    raise ValueError(f"mixed_precision must be auto, true or false, got {setting!r}")


def point_pruning(setting: float | str, default: float, device: torch.device, mixed_precision: bool) -> float:
    """LightGlue's ``width_confidence``; ``auto``: off (-1) under bfloat16 on CPU, else ``default``.

    Pruning gives every pair its own tensor shapes, and oneDNN builds new bfloat16 kernels for each
    new shape: measured on KITTI, LighterGlue took 330 ms per pair with pruning against 140 ms on
    repeated pairs and 210 ms without pruning. float32 and CUDA do not pay this.
    """
    if setting == "auto":
        return -1.0 if device.type == "cpu" and mixed_precision else default
    if isinstance(setting, (int, float)) and not isinstance(setting, bool):
        return float(setting)
    raise ValueError(f"width_confidence must be auto or a number (-1: off), got {setting!r}")


def autocast(device: torch.device, enabled: bool):
    """The extractor's mixed precision, the dtypes LightGlue's ``mp`` uses: bfloat16 on CPU, float16 on CUDA."""
    if not enabled:
        return nullcontext()
    return torch.autocast(device.type, dtype=torch.bfloat16 if device.type == "cpu" else torch.float16)


class LightGlueBackend(FeatureBackend):
    """``match`` for backends whose descriptors are device tensors: LightGlue's own mutual filter.

    LightGlue keeps a pair when it is the best of its row and of its column of the assignment and
    scores above ``filter_threshold``; no ratio test is added on top. Subclasses set ``device``,
    ``resize_max`` and ``mixed_precision``, build their ``matcher`` with ``use_matcher`` (mixed
    precision is LightGlue's own ``mp``), implement ``_detect``, and may keep their features in an
    on-disk cache (``use_cache``). The image is downscaled to ``resize_max``, the network runs under
    the backend's precision, and keypoints are reported in the original pixels.
    """

    device: torch.device
    resize_max: int | None
    mixed_precision: bool
    matcher: torch.nn.Module
    _cache: FeatureCache | None = None

    def use_matcher(self, preset: str, weights: Path, width_confidence: float | str, pruning: float, **conf) -> None:
        """LightGlue for ``preset`` from ``weights``; ``width_confidence`` "auto" prunes at ``pruning``
        except where pruning costs (``point_pruning``)."""
        self.matcher = load_lightglue(
            preset, weights, self.device, mp=self.mixed_precision,
            width_confidence=point_pruning(width_confidence, pruning, self.device, self.mixed_precision), **conf)

    def use_cache(self, folder: str | None, network: str, weights: Path, **settings) -> None:
        """Keep extracted features under ``folder`` (None: no cache), keyed by the network, its weights'
        digest, ``settings`` (all that changes the output) and the image."""
        if folder:
            self._cache = FeatureCache(folder, self.device)
            self._cache_id = (network, file_digest(weights), settings)

    def extract(self, image: np.ndarray) -> Features:
        if self._cache is None:
            return self._extract(image)
        network, revision, settings = self._cache_id
        key = cache_key(network, revision, image, **settings)
        return self._cache.get_or_compute(key, lambda: self._extract(image))

    def _extract(self, image: np.ndarray) -> Features:
        small, scale = downscale(image, self.resize_max)
        with torch.inference_mode(), autocast(self.device, self.mixed_precision):
            keypoints, descriptors, scores = self._detect(image_tensor(small, self.device))
        return Features(to_original(keypoints.float().cpu().numpy(), scale), descriptors.float(),
                        (image.shape[1], image.shape[0]), scores.float().cpu().numpy())

    def _detect(self, image: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Keypoints [N, 2] (pixels of ``image``), descriptors [N, D] and scores [N] of a [1, 3, H, W] image."""
        raise NotImplementedError

    def match(self, a: Features, b: Features) -> np.ndarray:
        if len(a) == 0 or len(b) == 0:
            return empty_matches()
        with torch.inference_mode():
            out = self.matcher({"image0": self._inputs(a), "image1": self._inputs(b)})
        return out["matches"][0].cpu().numpy().astype(np.int64)  # [M, 2]

    def _inputs(self, f: Features) -> dict[str, torch.Tensor]:
        # LightGlue normalises the pixel keypoints by image_size (W, H) itself (kornia's normalize_keypoints)
        return {"keypoints": torch.from_numpy(f.keypoints).to(self.device)[None],  # [1, N, 2]
                "descriptors": f.descriptors[None],  # [1, N, D]
                "image_size": torch.tensor([f.image_size], device=self.device)}  # [1, 2]
