"""The UniDepth adapter without the unidepth package: its pure conversions, its errors, its wiring."""

from __future__ import annotations

import sys
import types

import numpy as np
import pytest

from giga.depth import unidepth
from giga.depth.unidepth import UniDepth, model_inputs, to_prediction
from giga.errors import ComponentUnavailable, ConfigError
from giga.types import Frame, Intrinsics

KITTI = Intrinsics(707.0493, 707.0493, 604.0814, 180.5066, 1242, 375)


def kitti_frame() -> Frame:
    image = np.random.default_rng(0).integers(0, 256, (375, 1242, 3), dtype=np.uint8)
    return Frame(0, 0.0, image, KITTI)


def test_inputs_shrink_to_the_long_side_with_scaled_intrinsics():
    rgb, K = model_inputs(kitti_frame(), long_side=621, with_intrinsics=True)
    assert tuple(rgb.shape) == (3, 188, 621) and str(rgb.dtype) == "torch.uint8"
    np.testing.assert_allclose(K.numpy(), KITTI.scaled(621, 188).K, rtol=1e-6)
    assert K[0, 0] == pytest.approx(KITTI.fx / 2, rel=1e-6) and K[1, 2] == pytest.approx(KITTI.cy * 188 / 375, rel=1e-6)


def test_inputs_at_the_frame_size_keep_the_frame_and_its_camera():
    frame = kitti_frame()
    rgb, K = model_inputs(frame, long_side=None, with_intrinsics=True)
    np.testing.assert_array_equal(rgb.permute(1, 2, 0).numpy(), frame.image)
    np.testing.assert_allclose(K.numpy(), KITTI.K, rtol=1e-6)
    assert model_inputs(frame, long_side=None, with_intrinsics=False)[1] is None


def test_outputs_are_mapped_back_to_the_frame():
    frame = kitti_frame()
    h, w = 188, 621
    predicted = Intrinsics(350.0, 351.0, 300.5, 90.25, w, h)
    outputs = {"depth": np.full((1, h, w), 12.5, np.float32), "confidence": np.full((1, h, w), 1.2, np.float32),
               "intrinsics": predicted.K}
    pred = to_prediction(outputs, frame, use_predicted_intrinsics=True, source="unidepth-v2-vitl14@1d0d3c5")
    assert pred.depth.shape == (375, 1242) and pred.depth.dtype == np.float32 and pred.is_metric
    np.testing.assert_allclose(pred.depth, 12.5, rtol=1e-6)
    assert pred.confidence.shape == (375, 1242) and pred.confidence.max() <= 1.0
    k = pred.intrinsics
    assert (k.width, k.height) == (1242, 375)
    assert k.fx == pytest.approx(350.0 * 1242 / 621) and k.fy == pytest.approx(351.0 * 375 / 188)
    assert k.cx == pytest.approx(300.5 * 2) and k.cy == pytest.approx(90.25 * 375 / 188)
    assert to_prediction(outputs, frame, use_predicted_intrinsics=False, source="").intrinsics is None


def test_v1_outputs_have_no_confidence():
    frame = kitti_frame()
    outputs = {"depth": np.full((1, 375, 1242), 3.0, np.float32), "intrinsics": KITTI.K}
    pred = to_prediction(outputs, frame, use_predicted_intrinsics=True, source="")
    assert pred.confidence is None and pred.intrinsics == KITTI


def test_missing_package_names_the_install_command(monkeypatch):
    monkeypatch.setitem(sys.modules, "unidepth", None)  # import unidepth fails, installed or not
    with pytest.raises(ComponentUnavailable) as info:
        UniDepth()
    reason = info.value.reason
    assert 'pip install "unidepth @ git+https://github.com/lpiccinelli-eth/UniDepth.git@' in reason
    assert unidepth.CODE_COMMIT in reason and "requirements" in reason
    assert info.value.fallbacks == ("depth_anything_v2", "gt", "none")


@pytest.mark.parametrize("kwargs, needle", [
    ({"version": "v3"}, "depth.version"),
    ({"backbone": "vitb14"}, "depth.backbone"),
    ({"version": "v1", "resolution_level": 5}, "v2 only"),
    ({"resolution_level": 11}, "0-10"),
    ({"interpolation_mode": "linear"}, "interpolation_mode"),
])
def test_bad_options_fail_before_any_import(kwargs, needle):
    with pytest.raises(ConfigError, match=needle):
        UniDepth(**kwargs)


class FakeUniDepthV2:
    """Stands in for ``unidepth.models.UniDepthV2``: 7 m everywhere, a fixed predicted camera."""

    loaded_from = None

    @classmethod
    def from_pretrained(cls, folder):
        cls.loaded_from = folder
        return cls()

    def to(self, device):
        return self

    def eval(self):
        return self

    def infer(self, rgb, intrinsics=None):
        import torch

        self.calls = [*getattr(self, "calls", []), (tuple(rgb.shape), intrinsics)]
        _, h, w = rgb.shape
        K = torch.tensor([[0.9 * w, 0, w / 2], [0, 0.9 * w, h / 2], [0, 0, 1]]).unsqueeze(0)
        return {"depth": torch.full((1, 1, h, w), 7.0), "confidence": torch.full((1, 1, h, w), 0.5),
                "intrinsics": K, "points": None}


@pytest.fixture
def fake_unidepth(tmp_path, monkeypatch):
    """A fake unidepth package and a Hugging Face cache holding the pinned V2 ViT-L14 snapshot."""
    from huggingface_hub import constants

    commit = unidepth.REVISIONS[("v2", "vitl14")]
    snapshot = tmp_path / "hf" / "models--lpiccinelli--unidepth-v2-vitl14" / "snapshots" / commit
    snapshot.mkdir(parents=True)
    (snapshot / "config.json").write_text("{}")
    monkeypatch.setattr(constants, "HF_HUB_CACHE", str(tmp_path / "hf"))
    monkeypatch.setattr(constants, "HF_HUB_OFFLINE", True)
    package = types.ModuleType("unidepth")
    package.models = types.SimpleNamespace(UniDepthV2=FakeUniDepthV2)
    monkeypatch.setitem(sys.modules, "unidepth", package)
    monkeypatch.setitem(sys.modules, "unidepth.models", package.models)
    return snapshot


def test_wiring_with_a_fake_package(fake_unidepth, tmp_path):
    model = UniDepth(device="cpu", resolution_level=4, long_side=621, use_predicted_intrinsics=True,
                     cache=str(tmp_path / "depth"))
    assert FakeUniDepthV2.loaded_from == str(fake_unidepth) and model.net.resolution_level == 4
    frame = kitti_frame()
    pred = model.predict(frame)
    assert model.net.calls == [((3, 188, 621), None)]  # shrunk, and no camera given: it predicts one
    assert pred.depth.shape == (375, 1242) and np.allclose(pred.depth, 7.0)
    assert pred.source == "unidepth-v2-vitl14@1d0d3c5"
    assert pred.intrinsics.width == 1242 and pred.intrinsics.fx == pytest.approx(0.9 * 1242)
    again = model.predict(frame)
    assert len(model.net.calls) == 1, "the second prediction of the same frame comes from the cache"
    np.testing.assert_array_equal(again.depth, pred.depth)
    assert again.intrinsics == pred.intrinsics


def test_the_dataset_camera_is_given_by_default(fake_unidepth):
    model = UniDepth(device="cpu")
    pred = model.predict(kitti_frame())
    (shape, K), = model.net.calls
    assert shape == (3, 375, 1242) and pred.intrinsics is None
    np.testing.assert_allclose(K.numpy(), KITTI.K, rtol=1e-6)


def test_missing_weights_name_the_pinned_revision(fake_unidepth):
    with pytest.raises(ComponentUnavailable) as info:
        UniDepth(backbone="vits14", device="cpu")
    assert "lpiccinelli/unidepth-v2-vits14@045c7eff65610869bf4917432ec3ba0d739f0cb7" in info.value.reason
    assert info.value.fallbacks == ("depth_anything_v2", "gt", "none")
