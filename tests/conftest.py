"""Shared fixtures: where the real test data lives, a small run folder with a map, and tiny helpers."""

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


@pytest.fixture(scope="session")
def map_run(tmp_path_factory) -> Path:
    """A run folder of ``cli_helpers.MAP_RUN`` (8 synthetic frames, a Gaussian map), made once; read only."""
    from cli_helpers import MAP_RUN, map_run_dataset, run_cli

    from giga.eval.run_camera import read_intrinsics

    cwd = tmp_path_factory.mktemp("map_run")
    proc = run_cli("giga", *MAP_RUN, f"hydra.run.dir={cwd}/run", cwd=cwd, env={"OMP_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    run = cwd / "run"
    assert (run / "map.ply").is_file()
    assert read_intrinsics(run) == map_run_dataset().intrinsics  # the camera the tools read back
    return run
