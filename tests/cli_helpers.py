"""Running giga's console scripts as a user would: a subprocess, from a directory of our choosing."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

BIN = Path(sys.executable).parent
SMALL = ["data.n_frames=30", "data.width=160", "data.height=48"]
ORACLE = ["tracker=gt", "depth=gt"]  # for tests about the framework rather than the tracker
NO_MAP = ["map=none", "renderer=none", "loop=none", "backend=none"]  # the same, without map and loop closure
# The small run with a map that the tools which read run folders are tested on (the ``map_run`` fixture)
MAP_RUN_FRAMES, MAP_RUN_WIDTH, MAP_RUN_HEIGHT = 8, 160, 48
MAP_RUN = [*ORACLE, "map=gaussians", "renderer=cpu", "data.n_frames=30", f"data.end={MAP_RUN_FRAMES}",
           f"data.width={MAP_RUN_WIDTH}", f"data.height={MAP_RUN_HEIGHT}", "tracker.max_interval=3", "eval.lpips=false"]


def map_run_dataset():
    """The frames ``MAP_RUN`` tracks."""
    from giga.data.synthetic import SyntheticStreet

    return SyntheticStreet(n_frames=30, width=MAP_RUN_WIDTH, height=MAP_RUN_HEIGHT, end=MAP_RUN_FRAMES)


def run_cli(
    script: str, *args: str, cwd: Path, env: dict | None = None, timeout: int = 600
) -> subprocess.CompletedProcess:
    """Run a console script of this environment; ``env`` values of None remove that variable."""
    full_env = {**os.environ, "HYDRA_FULL_ERROR": "0", **(env or {})}
    full_env = {k: v for k, v in full_env.items() if v is not None}
    return subprocess.run([str(BIN / script), *args], cwd=cwd, env=full_env, capture_output=True, text=True,
                          timeout=timeout)


def read_metrics(run_dir: Path) -> dict:
    """The run's metrics.json, checked against its JSON Schema (``giga-eval --schema``) by jsonschema."""
    import jsonschema

    from giga.eval.metrics_file import json_schema

    metrics = json.loads((run_dir / "metrics.json").read_text())
    jsonschema.validate(metrics, json_schema())
    return metrics
