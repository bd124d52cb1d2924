"""Depth ``depth_anything_v2``: Depth Anything V2 metric depth through ``transformers``.

The second choice after UniDepth (``pip install transformers``, weights from the Hugging Face
cache). Depth Anything V2 ships metric heads for outdoor (Virtual KITTI, 80 m) and indoor
(Hypersim, 20 m) scenes; the head's output is a sigmoid times ``max_depth``, so ``max_depth``
rescales every depth linearly. Relative-depth checkpoints predict disparity, not metres, and
are refused.
"""

from __future__ import annotations

import uuid

from giga.depth.cache import DepthCache
from giga.depth.hub import snapshot
from giga.depth.resize import resize_depth
from giga.device import resolve_device
from giga.errors import ComponentUnavailable, ConfigError
from giga.frame_cache import cache_key
from giga.interfaces import DepthModel
from giga.types import DepthPrediction, Frame

OUTDOOR = "depth-anything/Depth-Anything-V2-Metric-Outdoor-Large-hf"
INDOOR = "depth-anything/Depth-Anything-V2-Metric-Indoor-Large-hf"
FALLBACK = ("gt", "none")
#: The checkpoints' own preprocessing (their preprocessor_config.json), for models built from a config.
PREPROCESSING = {"do_resize": True, "keep_aspect_ratio": True, "ensure_multiple_of": 14, "resample": 3,
                 "do_rescale": True, "do_normalize": True, "do_pad": False,
                 "image_mean": [0.485, 0.456, 0.406], "image_std": [0.229, 0.224, 0.225]}


class DepthAnythingV2(DepthModel):
    """Metric depth from a Depth Anything V2 checkpoint (``model``: a Hugging Face repo id).

    ``input_size`` (a multiple of 14, 518 in training): the frame is scaled, aspect kept, until one
    side reaches it (the side needing less scaling). ``max_depth`` overrides the checkpoint's depth
    range (80 outdoor, 20 indoor).
    """

    is_metric = True

    def __init__(
        self,
        # a metric Depth Anything V2 checkpoint on Hugging Face (indoor:
        # depth-anything/Depth-Anything-V2-Metric-Indoor-Large-hf); relative-depth ones are refused
        model: str = OUTDOOR,
        device: str = "auto",  # torch device: auto (cuda when there is one, else cpu) | cpu | cuda[:N]
        input_size: int = 518,  # network input (multiple of 14): the frame is scaled until one side reaches it
        revision: str | None = None,  # HF commit of the model repo; null: main as cached
        max_depth: float | None = None,  # metres the head spans; null: the checkpoint's (80 outdoor, 20 indoor)
        # folder of an on-disk depth cache shared by runs, e.g. depth.cache=~/.cache/giga/depth (null: none)
        cache: str | None = None,
    ):
        _check_input_size(input_size)
        transformers = _import_transformers()
        folder, commit = snapshot(model, revision, ["*.json", "*.safetensors"], FALLBACK)
        try:
            net = transformers.AutoModelForDepthEstimation.from_pretrained(folder)
            processor = _processor_class().from_pretrained(folder)
        except OSError as exc:  # a snapshot missing its weight or preprocessing file
            raise ComponentUnavailable(f"{model}@{commit} in {folder} is incomplete ({exc})", FALLBACK) from None
        if getattr(net.config, "depth_estimation_type", None) != "metric":
            raise ConfigError(f"depth.model={model} is not a metric Depth Anything checkpoint: "
                              f"use {OUTDOOR} or {INDOOR}")
        self._setup(net, processor, model, commit, device, input_size, max_depth, cache)

    @classmethod
    def from_config(cls, config, device: str = "auto", input_size: int = 518, max_depth: float | None = None,
                    cache: str | None = None):
        """The same model with random weights from a ``DepthAnythingConfig``: real code, no download.

        For tests and benchmarks; its predictions are in the right units but meaningless.
        """
        from transformers import AutoModelForDepthEstimation

        _check_input_size(input_size)
        self = cls.__new__(cls)
        net = AutoModelForDepthEstimation.from_config(config)
        processor = _processor_class()(**PREPROCESSING)
        self._setup(net, processor, "random", uuid.uuid4().hex, device, input_size, max_depth, cache)
        return self

    def _setup(self, net, processor, name, revision, device, input_size, max_depth, cache):
        self.device = resolve_device(device)
        self.net = net.to(self.device).eval()
        self.processor = processor
        self.name, self.revision, self.input_size = name, revision, input_size
        # the head is sigmoid * config.max_depth: rescaling its output is the same as rebuilding it
        self.max_depth = float(max_depth or net.config.max_depth)
        self.scale = self.max_depth / float(net.config.max_depth)
        self.cache = DepthCache(cache) if cache else None

    def predict(self, frame: Frame) -> DepthPrediction:
        if self.cache is None:
            return self._infer(frame)
        key = cache_key(self.name, self.revision, frame.image, input_size=self.input_size, max_depth=self.max_depth)
        return self.cache.get_or_compute(key, lambda: self._infer(frame))

    def _infer(self, frame: Frame) -> DepthPrediction:
        import torch

        size = {"height": self.input_size, "width": self.input_size}
        inputs = self.processor(images=frame.image, size=size, return_tensors="pt").to(self.device)
        with torch.inference_mode():
            depth = self.net(**inputs).predicted_depth[0].float().cpu().numpy() * self.scale
        return DepthPrediction(resize_depth(depth, frame.width, frame.height), is_metric=True,
                               source=f"{self.name}@{self.revision[:7]}")

    def close(self) -> None:
        self.net = None


def _check_input_size(input_size: int) -> None:
    if input_size < 14 or input_size % 14:
        raise ConfigError(f"depth.input_size={input_size} must be a positive multiple of 14 (518 in training)")


def _import_transformers():
    try:
        import transformers
    except ImportError as exc:
        raise ComponentUnavailable(f"depth=depth_anything_v2 needs transformers ({exc}): "
                                   "pip install 'giga-slam[depth]' (or pip install transformers)", FALLBACK) from None
    return transformers


def _processor_class():
    """DPT's PIL/numpy image processor: transformers 5 calls it ``DPTImageProcessorPil`` (its plain
    ``DPTImageProcessor`` needs torchvision); in transformers 4 the plain one is that processor."""
    import transformers

    return getattr(transformers, "DPTImageProcessorPil", None) or transformers.DPTImageProcessor
