"""Depth ``unidepth``: UniDepth metric depth, GigaSLAM's depth prior, through the ``unidepth`` package.

UniDepth is not on PyPI and its weights changed under the same names: GigaSLAM's results need V2
ViT-L14 at Hugging Face revision 1d0d3c5 (newer weights cost 7 dB PSNR on KITTI 06), and the code
of that time, UniDepth commit bebc4b2 (the last before the 2025 V2 release, the one MegaSAM vendors
beside the same weights). Both are pinned here; the package is imported only by the constructor,
which names the install command when it is missing.

Frames go in at their resolution (or shrunk to ``long_side``) with the dataset's intrinsics, unless
``use_predicted_intrinsics``, which lets UniDepth estimate the camera and returns its estimate.
"""

from __future__ import annotations

import importlib

import numpy as np

from giga.depth.cache import DepthCache
from giga.depth.hub import snapshot
from giga.depth.resize import fit_long_side, resize_depth, resize_image
from giga.device import resolve_device
from giga.errors import ComponentUnavailable, ConfigError
from giga.frame_cache import cache_key
from giga.interfaces import DepthModel
from giga.types import DepthPrediction, Frame, Intrinsics

CODE_COMMIT = "bebc4b2fdda5c223693c390739db76897aee42e5"
INSTALL = (
    f'pip install "unidepth @ git+https://github.com/lpiccinelli-eth/UniDepth.git@{CODE_COMMIT}" '
    "(this also installs the repository's pinned requirements.txt: torch 2.2.0, torchvision 0.17.0, "
    "xformers 0.0.24, numpy<2; so use a fresh environment, giga itself runs on torch 2.2)"
)
BACKBONES = {"v1": ("vitl14", "cnvnxtl"), "v2": ("vitl14", "vits14")}  # those of the pinned code
#: Hugging Face revisions of lpiccinelli/unidepth-<version>-<backbone> known to give GigaSLAM's results.
REVISIONS = {
    ("v2", "vitl14"): "1d0d3c52f60b5164629d279bb9a7546458e6dcc4",
    ("v2", "vits14"): "045c7eff65610869bf4917432ec3ba0d739f0cb7",
}
WEIGHT_FILES = ("config.json", "model.safetensors", "pytorch_model.bin")
INTERPOLATION_MODES = ("nearest", "nearest-exact", "bilinear", "bicubic")
FALLBACK = ("depth_anything_v2", "gt", "none")


class UniDepth(DepthModel):
    """UniDepth V2 (or V1) metric depth, with V2's per-pixel confidence.

    ``resolution_level`` (V2, 0-10) trades the network's pixel budget for speed (None: 10, the
    most); ``interpolation_mode`` (V2) is how it upsamples depth to its input (None: bilinear;
    nearest-exact keeps object edges from blending into flying pixels).
    """

    is_metric = True

    def __init__(
        self,
        version: str = "v2",  # v2 | v1
        backbone: str = "vitl14",  # v2: vitl14 | vits14; v1: vitl14 | cnvnxtl
        # HF commit of lpiccinelli/unidepth-<version>-<backbone>; null: giga's pin (v2), else main
        revision: str | None = None,
        # v2 only, 0-10: the network's pixel budget, speed vs detail; null: 10 (the most)
        resolution_level: int | None = None,
        # v2 only, depth upsampling: bilinear | nearest-exact | nearest | bicubic; null: bilinear
        # (nearest-exact keeps object edges from blending into flying pixels)
        interpolation_mode: str | None = None,
        # shrink frames to this longer side (px) before the network, e.g. 640; null: as they are
        long_side: int | None = None,
        device: str = "auto",  # torch device: auto (cuda when there is one, else cpu) | cpu | cuda[:N]
        # true: UniDepth estimates the camera (returned with the depth); false: the dataset's intrinsics go in
        use_predicted_intrinsics: bool = False,
        # folder of an on-disk depth cache shared by runs, e.g. depth.cache=~/.cache/giga/depth (null: none)
        cache: str | None = None,
    ):
        _check_options(version, backbone, resolution_level, interpolation_mode, long_side)
        models = _import_models()
        repo = f"lpiccinelli/unidepth-{version}-{backbone}"
        folder, commit = snapshot(repo, revision or REVISIONS.get((version, backbone)), WEIGHT_FILES, FALLBACK)
        net = getattr(models, f"UniDepth{version.upper()}").from_pretrained(str(folder))
        if resolution_level is not None:
            net.resolution_level = resolution_level
        if interpolation_mode is not None:
            net.interpolation_mode = interpolation_mode
        self.device = resolve_device(device)
        self.net = net.to(self.device).eval()
        self.repo, self.revision = repo, commit
        self.long_side, self.use_predicted_intrinsics = long_side, use_predicted_intrinsics
        self.params = {"resolution_level": resolution_level, "interpolation_mode": interpolation_mode,
                       "long_side": long_side}
        self.cache = DepthCache(cache) if cache else None

    def predict(self, frame: Frame) -> DepthPrediction:
        if self.cache is None:
            return self._infer(frame)
        k = frame.intrinsics
        given = None if self.use_predicted_intrinsics else [k.fx, k.fy, k.cx, k.cy]
        key = cache_key(self.repo, self.revision, frame.image, intrinsics=given, **self.params)
        return self.cache.get_or_compute(key, lambda: self._infer(frame))

    def _infer(self, frame: Frame) -> DepthPrediction:
        import torch

        rgb, K = model_inputs(frame, self.long_side, with_intrinsics=not self.use_predicted_intrinsics)
        with torch.inference_mode():
            out = self.net.infer(rgb.to(self.device), None if K is None else K.to(self.device))
        arrays = {name: out[name][0].float().cpu().numpy() for name in ("depth", "confidence", "intrinsics")
                  if out.get(name) is not None}
        source = f"{self.repo.split('/')[-1]}@{self.revision[:7]}"
        return to_prediction(arrays, frame, self.use_predicted_intrinsics, source)

    def close(self) -> None:
        self.net = None


def model_inputs(frame: Frame, long_side: int | None, with_intrinsics: bool):
    """UniDepth's input: [3, h, w] uint8 RGB at the network size and, if given, its [3, 3] K there."""
    import torch

    width, height = fit_long_side(frame.width, frame.height, long_side)
    image = np.ascontiguousarray(resize_image(frame.image, width, height))
    rgb = torch.from_numpy(image).permute(2, 0, 1)
    if not with_intrinsics:
        return rgb, None
    return rgb, torch.from_numpy(frame.intrinsics.scaled(width, height).K.astype(np.float32))


def to_prediction(outputs: dict[str, np.ndarray], frame: Frame, use_predicted_intrinsics: bool,
                  source: str) -> DepthPrediction:
    """A prediction at the frame's resolution from one image's ``infer`` output, as numpy arrays.

    ``outputs``: depth [1, h, w] metres, confidence [1, h, w] (V2 only), intrinsics [3, 3] for the
    h x w input; depth, confidence and the predicted camera are all mapped back to the frame.
    """
    depth = outputs["depth"][0]
    height, width = depth.shape
    confidence = outputs.get("confidence")
    if confidence is not None:
        confidence = np.clip(resize_image(confidence[0].astype(np.float32), frame.width, frame.height), 0, 1)
    intrinsics = None
    if use_predicted_intrinsics:
        intrinsics = Intrinsics.from_K(outputs["intrinsics"], width, height).scaled(frame.width, frame.height)
    return DepthPrediction(resize_depth(depth, frame.width, frame.height), is_metric=True,
                           confidence=confidence, intrinsics=intrinsics, source=source)


def _check_options(version, backbone, resolution_level, interpolation_mode, long_side) -> None:
    if version not in BACKBONES:
        raise ConfigError(f"depth.version={version!r}: choose one of {', '.join(BACKBONES)}")
    if backbone not in BACKBONES[version]:
        raise ConfigError(f"depth.backbone={backbone!r}: UniDepth {version} has {', '.join(BACKBONES[version])}")
    if version == "v1" and (resolution_level is not None or interpolation_mode is not None):
        raise ConfigError("depth.resolution_level and depth.interpolation_mode exist for UniDepth v2 only: "
                          "leave them null with depth.version=v1")
    if resolution_level is not None and resolution_level not in range(11):
        raise ConfigError(f"depth.resolution_level={resolution_level}: use an integer 0-10 or null")
    if interpolation_mode is not None and interpolation_mode not in INTERPOLATION_MODES:
        raise ConfigError(f"depth.interpolation_mode={interpolation_mode!r}: use {', '.join(INTERPOLATION_MODES)}")
    if long_side is not None and long_side < 14:
        raise ConfigError(f"depth.long_side={long_side}: use null or a size in pixels (e.g. 640)")


def _import_models():
    """``unidepth.models``, or ComponentUnavailable with the install command."""
    try:
        return importlib.import_module("unidepth.models")
    except (ImportError, RuntimeError) as exc:  # RuntimeError: torchvision or xformers built for another torch
        raise ComponentUnavailable(f"depth=unidepth needs the unidepth package ({exc}); install it with: {INSTALL}",
                                   fallback=FALLBACK) from None
