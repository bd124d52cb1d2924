"""Shared fixtures: where the real test data lives, and tiny helpers."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _test_data_root() -> Path | None:
    env = os.environ.get("GIGA_TEST_DATA")
    if env:
        return Path(env)
    default = REPO.parent / "shared" / "data"
    return default if default.is_dir() else None


@pytest.fixture(scope="session")
def test_data() -> Path:
    """The real data folder (``GIGA_TEST_DATA``, default ``../shared/data``); skips when absent."""
    root = _test_data_root()
    if root is None or not root.is_dir():
        pytest.skip("real test data not found: set GIGA_TEST_DATA to the shared data folder")
    return root


@pytest.fixture(scope="session")
def kitti_root(test_data: Path) -> Path:
    root = test_data / "kitti_odometry"
    if not (root / "sequences" / "06").is_dir():
        pytest.skip(f"KITTI odometry frames not found under {root}")
    return root
