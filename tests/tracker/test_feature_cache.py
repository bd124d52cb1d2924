"""The on-disk feature cache: a run from it extracts nothing and tracks as the run that filled it."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from giga.data.synthetic import SyntheticStreet
from giga.tracker.features.disk_lightglue import DiskLightGlue


@pytest.fixture(scope="module")
def images():
    street = SyntheticStreet(n_frames=20, width=320, height=96)
    return [street.frame(i).image for i in (0, 1)]


def test_features_from_the_cache_are_the_features_and_match_the_same(tmp_path, images, monkeypatch):
    fresh = DiskLightGlue(resize_max=320, mixed_precision=False, cache=str(tmp_path))
    a = [fresh.extract(image) for image in images]
    assert len(list(tmp_path.rglob("*.npz"))) == 2
    cached = DiskLightGlue(resize_max=320, mixed_precision=False, cache=str(tmp_path))
    monkeypatch.setattr(cached, "_extract", lambda image: pytest.fail("the cache was not used"))
    b = [cached.extract(image) for image in images]
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.keypoints, y.keypoints)
        np.testing.assert_array_equal(x.scores, y.scores)
        assert isinstance(y.descriptors, torch.Tensor) and torch.equal(x.descriptors, y.descriptors)
    np.testing.assert_array_equal(fresh.match(*a), fresh.match(*b))


def test_other_settings_are_other_entries(tmp_path, images):
    DiskLightGlue(resize_max=320, mixed_precision=False, cache=str(tmp_path)).extract(images[0])
    DiskLightGlue(resize_max=256, mixed_precision=False, cache=str(tmp_path)).extract(images[0])
    assert len(list(tmp_path.rglob("*.npz"))) == 2


def test_an_unreadable_entry_is_recomputed(tmp_path, images, caplog):
    backend = DiskLightGlue(resize_max=320, mixed_precision=False, cache=str(tmp_path))
    first = backend.extract(images[0])
    (entry,) = tmp_path.rglob("*.npz")
    entry.write_bytes(b"truncated")
    again = backend.extract(images[0])
    np.testing.assert_array_equal(first.keypoints, again.keypoints)
    assert "features cache: ignoring unreadable" in caplog.text
