"""logger=rerun: a run's recording holds its poses, keyframe images and depth, paths, figures and map,
read back from run.rrd with rerun's own reader."""

from __future__ import annotations

import shutil
from collections import defaultdict

import numpy as np
import pytest
import rerun as rr
from cli_helpers import NO_MAP, ORACLE, SMALL, run_cli

from giga.callbacks.rerun_logger import RECORDING, RerunLogger
from giga.errors import ConfigError
from giga.eval.trajectory_io import read_trajectory
from giga.map.ply import load_ply
from giga.pipeline import RunResult


def _chunks(path) -> dict[str, list]:
    by_entity = defaultdict(list)
    for chunk in rr.chunk.RrdReader(str(path)).stream():
        by_entity[chunk.entity_path].append(chunk)
    return by_entity


def _column(chunks, suffix: str) -> list:
    """Every row's value of the column whose name ends with ``suffix``, in chunk order."""
    values = []
    for chunk in chunks:
        batch = chunk.to_record_batch()
        names = [n for n in batch.schema.names if n.endswith(suffix)]
        if names:
            values += batch.column(names[0]).to_pylist()
    return values


def _rows_on_frame_timeline(chunks) -> int:
    return sum(c.num_rows for c in chunks if "frame" in c.timeline_names)


@pytest.mark.slow
def test_a_run_is_recorded_on_its_timeline(tmp_path):
    n = 12
    proc = run_cli("giga", "logger=rerun", *SMALL, *ORACLE, *NO_MAP, f"data.end={n}", "tracker.max_interval=4",
                   f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    run = tmp_path / "run"
    chunks = _chunks(run / RECORDING)
    _, keyframes = read_trajectory(run / "keyframes.txt", "tum")
    assert _rows_on_frame_timeline(chunks["/world/camera"]) >= n  # every frame's pose (and each keyframe's camera)
    assert _rows_on_frame_timeline(chunks["/world/camera/image"]) == len(keyframes) >= 3
    assert _rows_on_frame_timeline(chunks["/world/camera/depth"]) == len(keyframes)  # depth=gt
    assert _column(chunks["/tracking/lost"], "Scalars:scalars") == [[0.0]] * n
    assert _column(chunks["/run/keyframes"], "Scalars:scalars")[-1] == [float(len(keyframes))]
    strips = _column(chunks["/world/trajectory/estimate"], "LineStrips3D:strips")
    assert np.allclose(np.array(strips[-1]), keyframes[:, :3, 3], atol=1e-5)  # the last path is the final one
    truth = _column(chunks["/world/trajectory/ground_truth"], "LineStrips3D:strips")
    assert np.allclose(np.array(truth[-1]), keyframes[:, :3, 3], atol=1e-5)  # tracker=gt: the same path
    assert "/config" in chunks


def test_the_final_map_is_sent_once_written(map_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(map_run, run)
    (run / RECORDING).unlink(missing_ok=True)
    logger = RerunLogger(dir=str(run), max_map_points=100)
    logger.on_run_start(RunResult())
    logger.on_metrics({})
    logger.close()
    points = _column(_chunks(run / RECORDING)["/world/map"], "Points3D:positions")
    splats = load_ply(str(run / "map.ply"))
    opaque = splats.means.numpy()[np.argsort(-splats.opacities.numpy(), kind="stable")[:100]]
    assert np.allclose(np.array(points), opaque, atol=1e-6)


def test_settings_that_record_nothing_are_refused():
    with pytest.raises(ConfigError, match="records nothing"):
        RerunLogger(save=False)
    with pytest.raises(ConfigError, match="image_width"):
        RerunLogger(dir="x", image_width=0)
