"""Shared data of the loop tests: the synthetic street (one lap and a revisit) and a vocabulary."""

from __future__ import annotations

import os

import pytest

from giga.data.synthetic import SyntheticStreet
from giga.testing.contracts import keyframes_from


@pytest.fixture(scope="session")
def loop_cache(tmp_path_factory):
    """A private cache dir, so the built-in vocabulary is trained (not read from ~/.cache) once per session."""
    old = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("cache"))
    yield os.environ["XDG_CACHE_HOME"]
    if old is None:
        os.environ.pop("XDG_CACHE_HOME")
    else:
        os.environ["XDG_CACHE_HOME"] = old


@pytest.fixture(scope="session")
def vocab(loop_cache):
    from giga.loop.default_vocabulary import default_vocabulary

    return default_vocabulary()


@pytest.fixture(scope="session")
def street():
    ds = SyntheticStreet()  # 150 frames: raw frame ds.loop_frame (140) is back at frame 0
    assert ds.loop_frame == 140
    return ds, list(ds)


@pytest.fixture(scope="session")
def street_keyframes(street):
    """Every third frame as a keyframe with GT pose and depth (the gt tracker's 2.5 m gate): 50 keyframes."""
    return keyframes_from(street[1], step=3)
