"""The on-disk depth cache: exact round trips, keys that change with what the depth depends on."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from giga.depth.cache import DepthCache
from giga.frame_cache import cache_key
from giga.types import DepthPrediction, Intrinsics

IMAGE = np.random.default_rng(0).integers(0, 256, (48, 160, 3), dtype=np.uint8)


def prediction(with_extras: bool = True) -> DepthPrediction:
    rng = np.random.default_rng(1)
    depth = (rng.random((48, 160)) * 80).astype(np.float32)
    depth[0, :5] = 0.0
    return DepthPrediction(depth, confidence=rng.random((48, 160)).astype(np.float32) if with_extras else None,
                           intrinsics=Intrinsics(120.5, 121.0, 80.25, 24.0, 160, 48) if with_extras else None,
                           source="unidepth-v2-vitl14@1d0d3c5")


@pytest.mark.parametrize("with_extras", [True, False])
def test_round_trip_is_exact(tmp_path, with_extras):
    cache, pred = DepthCache(tmp_path), prediction(with_extras)
    key = cache_key("m", "r", IMAGE)
    assert cache.get(key) is None
    cache.put(key, pred)
    back = cache.get(key)
    np.testing.assert_array_equal(back.depth, pred.depth)
    assert back.depth.dtype == np.float32 and back.is_metric and back.source == pred.source
    assert back.intrinsics == pred.intrinsics
    if with_extras:
        np.testing.assert_array_equal(back.confidence, pred.confidence)
    else:
        assert back.confidence is None
    assert not list(tmp_path.rglob("*.tmp")), "no temporary file is left behind"


def test_key_changes_with_everything_the_depth_depends_on():
    base = cache_key("m", "r", IMAGE, long_side=None)
    other_image = IMAGE.copy()
    other_image[0, 0, 0] ^= 1
    variants = [cache_key("m2", "r", IMAGE, long_side=None), cache_key("m", "r2", IMAGE, long_side=None),
                cache_key("m", "r", IMAGE, long_side=640), cache_key("m", "r", other_image, long_side=None),
                cache_key("m", "r", IMAGE[:, :80], long_side=None)]
    assert len({base, *variants}) == 1 + len(variants)
    assert cache_key("m", "r", IMAGE.copy(), long_side=None) == base


def test_corrupt_entry_is_ignored_and_recomputed(tmp_path, caplog):
    cache, key = DepthCache(tmp_path), cache_key("m", "r", IMAGE)
    cache.put(key, prediction())
    cache.path(key).write_bytes(b"PK\x03\x04 truncated")
    calls = []

    def compute():
        calls.append(1)
        return prediction()

    with caplog.at_level(logging.WARNING, logger="giga"):
        pred = cache.get_or_compute(key, compute)
    assert calls == [1] and "unreadable" in caplog.text
    np.testing.assert_array_equal(pred.depth, prediction().depth)
    assert cache.get(key) is not None, "the recomputed prediction replaced the corrupt entry"
    cache.get_or_compute(key, compute)
    assert calls == [1]
