"""Depth Anything V2 through transformers, on a tiny randomly initialised model (no download)."""

from __future__ import annotations

import numpy as np
import pytest

from giga.depth.depth_anything import DepthAnythingV2
from giga.errors import ComponentUnavailable, ConfigError
from giga.testing.contracts import DepthModelContract, synthetic_frames
from giga.types import Frame, Intrinsics

pytest.importorskip("transformers")


def tiny_config(max_depth: int = 80, kind: str = "metric"):
    """A four-layer, 32-wide Dinov2 + DPT head: the real model code in a few milliseconds."""
    from transformers import DepthAnythingConfig, Dinov2Config

    backbone = Dinov2Config(image_size=28, patch_size=14, hidden_size=32, num_hidden_layers=4, num_attention_heads=2,
                            intermediate_size=64, out_features=["stage1", "stage2", "stage3", "stage4"],
                            reshape_hidden_states=False)
    return DepthAnythingConfig(backbone_config=backbone, reassemble_hidden_size=32, neck_hidden_sizes=[8, 16, 32, 32],
                               fusion_hidden_size=16, head_hidden_size=8, depth_estimation_type=kind,
                               max_depth=max_depth)


def tiny_model(seed: int = 0, **kwargs) -> DepthAnythingV2:
    import torch

    torch.manual_seed(seed)
    return DepthAnythingV2.from_config(tiny_config(), device="cpu", input_size=28, **kwargs)


def odd_frame(width: int, height: int) -> Frame:
    image = np.random.default_rng(width).integers(0, 256, (height, width, 3), dtype=np.uint8)
    return Frame(0, 0.0, image, Intrinsics(0.8 * width, 0.8 * width, width / 2, height / 2, width, height))


class TestTinyDepthAnythingV2(DepthModelContract):
    def make(self):
        return tiny_model()


@pytest.mark.parametrize("size", [(97, 41), (33, 65), (160, 48)])
def test_depth_has_the_frame_shape_in_metres(size):
    frame = odd_frame(*size)
    pred = tiny_model().predict(frame)
    assert pred.depth.shape == (frame.height, frame.width) and pred.depth.dtype == np.float32
    assert pred.is_metric and np.isfinite(pred.depth).all()
    assert (pred.depth > 0).all() and (pred.depth <= 80).all()  # a sigmoid head spans (0, max_depth)


def test_max_depth_rescales_linearly():
    frame = synthetic_frames()[0]
    base = tiny_model(seed=3).predict(frame).depth
    half = tiny_model(seed=3, max_depth=40).predict(frame).depth
    np.testing.assert_allclose(half, base * 0.5, rtol=1e-5)


def test_cached_predictions_are_reused(tmp_path):
    model, frame = tiny_model(cache=str(tmp_path)), synthetic_frames()[0]
    first = model.predict(frame)
    assert len(list(tmp_path.rglob("*.npz"))) == 1
    model.net = None  # a second prediction must not touch the network
    np.testing.assert_array_equal(model.predict(frame).depth, first.depth)


def test_input_size_must_be_a_multiple_of_14():
    with pytest.raises(ConfigError, match="multiple of 14"):
        DepthAnythingV2.from_config(tiny_config(), device="cpu", input_size=500)


def fake_hub_cache(root, repo_id: str, kind: str = "metric") -> str:
    """Save a tiny model and its processor the way the Hugging Face cache lays out a snapshot."""
    import torch

    from giga.depth.depth_anything import PREPROCESSING, _processor_class

    commit = "0123456789abcdef0123456789abcdef01234567"
    repo = root / f"models--{repo_id.replace('/', '--')}"
    snapshot = repo / "snapshots" / commit
    torch.manual_seed(0)
    from transformers import AutoModelForDepthEstimation

    AutoModelForDepthEstimation.from_config(tiny_config(kind=kind)).save_pretrained(snapshot)
    _processor_class()(**PREPROCESSING).save_pretrained(snapshot)
    (repo / "refs").mkdir()
    (repo / "refs" / "main").write_text(commit)
    return commit


@pytest.fixture
def offline_cache(tmp_path, monkeypatch):
    from huggingface_hub import constants

    monkeypatch.setattr(constants, "HF_HUB_CACHE", str(tmp_path))
    monkeypatch.setattr(constants, "HF_HUB_OFFLINE", True)
    return tmp_path


def test_loads_from_the_hugging_face_cache_offline(offline_cache):
    commit = fake_hub_cache(offline_cache, "giga-test/tiny-da")
    model = DepthAnythingV2("giga-test/tiny-da", device="cpu", input_size=28)
    assert model.revision == commit
    pred = model.predict(odd_frame(64, 30))
    assert pred.depth.shape == (30, 64) and pred.source == "giga-test/tiny-da@0123456"
    scaled = DepthAnythingV2("giga-test/tiny-da", device="cpu", input_size=28, max_depth=20).predict(odd_frame(64, 30))
    np.testing.assert_allclose(scaled.depth, pred.depth * 0.25, rtol=1e-5)


def test_relative_checkpoints_are_refused(offline_cache):
    fake_hub_cache(offline_cache, "giga-test/tiny-relative", kind="relative")
    with pytest.raises(ConfigError, match="not a metric"):
        DepthAnythingV2("giga-test/tiny-relative", device="cpu", input_size=28)


def test_missing_weights_name_the_repo_and_cache(offline_cache):
    with pytest.raises(ComponentUnavailable) as info:
        DepthAnythingV2(device="cpu")
    reason = info.value.reason
    assert "depth-anything/Depth-Anything-V2-Metric-Outdoor-Large-hf@main" in reason
    assert str(offline_cache) in reason and "hf download" in reason
    assert info.value.fallbacks == ("gt", "none")
