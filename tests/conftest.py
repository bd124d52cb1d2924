"""Shared fixtures: a small run folder with a map, and tiny helpers (the real data: giga.testing.pytest_plugin)."""

# ruff: noqa: E402 (the threading policy is set before numpy loads)
from __future__ import annotations

from giga.device import sleeping_idle_threads

sleeping_idle_threads()  # the tests run the way giga runs: idle pool threads sleep

from pathlib import Path

import pytest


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
