"""Every registered feature backend on real KITTI 06 frames with its real weights, and the weight resolver.

The backends are the options of the ``tracker/features`` group (a new YAML file there is tested
here with nothing else to edit). Each is built once, offline, against an empty torch hub cache (so
the weights come from the installed packages and nothing is downloaded or copied), and each frame
is extracted once.
"""

from __future__ import annotations

import importlib
import inspect
import re
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from giga.data.kitti import KittiOdometry
from giga.errors import ComponentUnavailable, ConfigError
from giga.geometry import relative, rotation_angle_deg
from giga.plugins.catalog import list_options
from giga.testing.configs import composed
from giga.tracker.features.base import FeatureBackend
from giga.tracker.features.lightglue import LightGlueBackend
from giga.tracker.features.opencv import SIFTFeatures
from giga.weights import WeightFile, resolve_weights

CONF = Path(__file__).resolve().parents[2] / "conf" / "tracker" / "features"
BACKENDS = [o.name for o in list_options() if o.group == "tracker/features" and o.distribution == "giga-slam"]
PAIRS = (0, 8, 16, 24, 32, 40)  # frames i, i + 3 checked against ground truth
MAX_ROTATION_ERROR_DEG = 0.5


def test_the_registry_lists_the_shipped_backends():
    assert {"sift", "orb", "xfeat", "disk_lightglue"} <= set(BACKENDS)
    assert set(BACKENDS) == {p.stem for p in CONF.glob("*.yaml")}


def build(config: str) -> FeatureBackend:
    """The backend as ``giga tracker/features=CONFIG device=cpu`` composes it (its YAML over its class's schema)."""
    from hydra.utils import instantiate

    return instantiate(composed(f"tracker/features={config}", "device=cpu").tracker.features)


@pytest.fixture(scope="module")
def kitti(kitti_root) -> KittiOdometry:
    return KittiOdometry(kitti_root, "06")


@pytest.fixture(scope="module")
def empty_hub(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("hub")


@pytest.fixture(scope="module", params=BACKENDS)
def backend(request, empty_hub):
    """(name, backend, cache of extracted frames) built from its config, offline, with an empty hub cache."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("GIGA_OFFLINE", "1")
        mp.setattr(torch.hub, "get_dir", lambda: str(empty_hub))
        built = build(request.param)
    assert not any(empty_hub.rglob("*")), "building a backend must not write into the hub cache"
    return request.param, built, {}


def features(backend, kitti, i):
    _, be, cache = backend
    if i not in cache:
        cache[i] = be.extract(kitti.frame(i).image)
    return cache[i]


def test_extract_real_frame(backend, kitti):
    name, be, _ = backend
    f = features(backend, kitti, 0)
    n = len(f)
    assert 1000 <= n <= be.max_keypoints, f"{name}: {n} keypoints"
    assert f.keypoints.shape == (n, 2) and f.keypoints.dtype == np.float32
    assert f.image_size == (1226, 370)
    assert (f.keypoints >= -0.5).all() and (f.keypoints <= np.array([1225.5, 369.5])).all()
    assert f.scores is not None and f.scores.shape == (n,)
    width = features(backend, kitti, 3).descriptors.shape[1]
    assert tuple(f.descriptors.shape) == (n, width) and width >= 32, f"{name}: one descriptor width per backend"
    if isinstance(be, LightGlueBackend):  # LightGlue matches on the device, where the descriptors stay
        assert isinstance(f.descriptors, torch.Tensor) and f.descriptors.device.type == "cpu"


def test_match_with_itself_is_identity(backend, kitti):
    _, be, _ = backend
    f = features(backend, kitti, 0)
    m = be.match(f, f)
    assert m.dtype == np.int64 and m.ndim == 2 and m.shape[1] == 2
    assert len(m) >= 0.9 * len(f)
    assert np.mean(m[:, 0] == m[:, 1]) >= 0.99


def test_rotation_against_ground_truth(backend, kitti):
    """E by RANSAC (0.5 px) + recoverPose on the matches of frames i, i + 3 vs the KITTI poses."""
    name, be, _ = backend
    K = kitti.intrinsics.K
    errors = []
    for i in PAIRS:
        a, b = features(backend, kitti, i), features(backend, kitti, i + 3)
        m = be.match(a, b)
        pa, pb = a.keypoints[m[:, 0]].astype(np.float64), b.keypoints[m[:, 1]].astype(np.float64)
        E, inliers = cv2.findEssentialMat(pa, pb, K, cv2.RANSAC, 0.999, 0.5)
        _, R, _, _ = cv2.recoverPose(E[:3], pa, pb, K, mask=inliers)
        truth = relative(kitti.frame(i + 3).gt_pose, kitti.frame(i).gt_pose)[:3, :3]  # cam_{i+3} <- cam_i
        errors.append(rotation_angle_deg(R.T @ truth))
    print(f"\n{name}: rotation error (deg) of pairs {PAIRS} (+3): {np.round(errors, 3).tolist()}")
    assert max(errors) < MAX_ROTATION_ERROR_DEG


def test_resize_max_reports_original_pixels(kitti):
    """SIFT at 800 px wide against full-size SIFT on the same frame: the same points, in frame pixels."""
    image = kitti.frame(0).image
    small, full = SIFTFeatures(resize_max=800), SIFTFeatures()
    a, b = small.extract(image), full.extract(image)
    assert a.image_size == b.image_size == (1226, 370)
    m = full.match(a, b)
    assert len(m) > 500
    assert np.median(np.linalg.norm(a.keypoints[m[:, 0]] - b.keypoints[m[:, 1]], axis=1)) < 0.5


@pytest.mark.parametrize("config", BACKENDS)
def test_config_names_every_argument(config):
    node = OmegaConf.to_container(composed(f"tracker/features={config}").tracker.features)  # unresolved
    module, _, cls = node.pop("_target_").rpartition(".")
    assert set(node) == set(inspect.signature(getattr(importlib.import_module(module), cls)).parameters)
    assert node.get("device", "${device}") == "${device}"


# -- the weight resolver ------------------------------------------------------------------------
@pytest.fixture
def places(tmp_path, monkeypatch):
    """A hub cache and an installed package `fakeweights` (importing it would fail), both holding w.pth."""
    hub = tmp_path / "hub"
    (hub / "checkpoints").mkdir(parents=True)
    (hub / "checkpoints" / "w.pth").write_bytes(b"hub")
    package = tmp_path / "site" / "fakeweights"
    (package / "weights").mkdir(parents=True)
    (package / "__init__.py").write_text("raise ImportError('a weight package must never be imported')\n")
    (package / "weights" / "w.pth").write_bytes(b"package")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    monkeypatch.setattr(torch.hub, "get_dir", lambda: str(hub))
    monkeypatch.setenv("GIGA_OFFLINE", "1")
    spec = WeightFile(name="w.pth", key="tracker.features.weights", package="fakeweights",
                      package_path="weights/w.pth", pip="fake-weights==1.0", urls=("https://example.invalid/w.pth",))
    explicit = tmp_path / "mine.pth"
    explicit.write_bytes(b"explicit")
    return spec, explicit, hub / "checkpoints" / "w.pth", package / "weights" / "w.pth"


def test_resolver_order_explicit_hub_package_error(places):
    spec, explicit, cached, shipped = places
    assert resolve_weights(spec, explicit) == explicit
    assert resolve_weights(spec) == cached
    cached.unlink()
    assert resolve_weights(spec) == shipped
    assert "fakeweights" not in sys.modules
    shipped.unlink()
    with pytest.raises(ComponentUnavailable) as error:
        resolve_weights(spec)
    message = str(error.value)
    for part in ("w.pth", str(cached), "package fakeweights", "GIGA_OFFLINE",
                 "pip install --no-deps fake-weights==1.0", "tracker.features.weights="):
        assert part in message


def test_resolver_finds_an_alias_in_the_hub_cache(places):
    spec, _, cached, _ = places
    cached.rename(cached.with_name("kornia-name.pth"))
    alias = WeightFile(**{**spec.__dict__, "aliases": ("kornia-name.pth",)})
    assert resolve_weights(alias) == cached.with_name("kornia-name.pth")


def test_resolver_downloads_into_the_hub_cache_when_online(places, tmp_path, monkeypatch):
    spec, _, cached, shipped = places
    cached.unlink()
    shipped.unlink()
    source = tmp_path / "remote.pth"
    source.write_bytes(b"downloaded")
    monkeypatch.delenv("GIGA_OFFLINE")
    online = WeightFile(**{**spec.__dict__, "urls": ("http://127.0.0.1:9/unreachable.pth", source.as_uri())})
    assert resolve_weights(online) == cached and cached.read_bytes() == b"downloaded"
    cached.unlink()
    with pytest.raises(ComponentUnavailable, match=r"http://127\.0\.0\.1:9/unreachable\.pth \(unreachable\)"):
        resolve_weights(WeightFile(**{**spec.__dict__, "urls": online.urls[:1]}))


def test_missing_explicit_path_names_it(places, tmp_path):
    spec, _, _, _ = places
    missing = tmp_path / "nowhere" / "w.pth"
    with pytest.raises(ConfigError, match=re.escape(f"tracker.features.weights='{missing}'")):
        resolve_weights(spec, missing)


@pytest.mark.parametrize("module, cls, key", [
    ("giga.tracker.features.disk_lightglue", "DiskLightGlue", "disk_weights"),
    ("giga.tracker.features.xfeat", "XFeatLighterGlue", "lighterglue_weights"),
])
def test_backend_rejects_a_missing_weight_path(module, cls, key, tmp_path):
    missing = str(tmp_path / "gone.pth")
    with pytest.raises(ConfigError, match=re.escape(f"tracker.features.{key}='{missing}'")):
        getattr(importlib.import_module(module), cls)(device="cpu", **{key: missing})


def test_resize_max_auto_is_a_cpu_budget_and_full_size_on_cuda():
    import torch

    from giga.tracker.features.resize import CPU_RESIZE_MAX, check_resize_max

    assert check_resize_max("auto", torch.device("cpu")) == CPU_RESIZE_MAX
    assert check_resize_max("auto", torch.device("cuda")) is None  # the paper's full-size DISK
    assert check_resize_max(800, torch.device("cuda")) == 800
    with pytest.raises(ValueError, match="resize_max must be null or an integer"):
        check_resize_max("auto")  # a backend without a device has no auto
