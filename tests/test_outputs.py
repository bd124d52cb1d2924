"""Writing the run folder whatever went wrong: unusable poses, most frames lost, a failed evaluation."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from giga.callbacks.journal import JournalCallback
from giga.data.synthetic import SyntheticStreet
from giga.eval.trajectory_io import read_trajectory
from giga.geometry import make_pose
from giga.outputs import frame_counts, run_status, write_run
from giga.pipeline import Components, FrameRecord, Pipeline, RunResult
from giga.testing.configs import composed
from giga.tracker.ground_truth import GroundTruthTracker
from giga.types import TrackResult

N = 12


@pytest.fixture(scope="module")
def cfg():
    """The real composed config, without the image metrics (no map here)."""
    return composed("eval.image_metrics=false", "output.save_map=false")


@pytest.fixture(scope="module")
def street():
    return SyntheticStreet(n_frames=N, width=64, height=24)


class FaultyTracker(GroundTruthTracker):
    """Ground truth, except that frames ``bad`` get ``pose`` (the input under test) and frames
    ``lost`` are reported lost."""

    def __init__(self, bad=(), pose=None, lost=()):
        super().__init__(min_translation_m=2.0, max_interval=0)
        self.bad, self.pose, self.lost = set(bad), pose, set(lost)

    def track(self, frame, depth, context):
        result = super().track(frame, depth, context)
        if frame.index in self.bad:
            # a tracker's own flags in its diagnostics, as dfvo writes them: the pipeline overrules them
            return TrackResult(self.pose.copy(), is_keyframe=True,
                               diagnostics={"keyframe": True, "tracking_lost": False})
        if frame.index in self.lost:
            return replace(result, tracking_lost=True, diagnostics={"model": "lost"})
        return result


def run_folder(tmp_path, tracker, dataset, cfg, frames=None):
    """Run ``frames`` (default: the dataset's) through the pipeline and write the run folder."""
    components = Components(tracker=tracker)
    result = Pipeline(components, [JournalCallback(tmp_path)]).run(
        dataset if frames is None else frames)
    metrics = write_run(tmp_path, result, dataset, components, [], cfg)
    return result, metrics


def sheared():
    pose = make_pose(np.eye(3), [0.0, 0.0, 1.0])
    pose[0, 1] = 0.4  # |R^T R - I| = 0.4
    return pose


@pytest.mark.parametrize("pose", [np.full((4, 4), np.nan), sheared()], ids=["nan", "not_orthonormal"])
def test_unusable_pose_is_predicted_and_every_frame_written(tmp_path, street, cfg, pose):
    result, metrics = run_folder(tmp_path, FaultyTracker(bad={5}, pose=pose), street, cfg)
    assert result.completed and metrics["status"] == "completed"
    assert metrics["n_frames"] == N and metrics["n_predicted"] == 1 and metrics["n_lost"] == 1
    stamps, poses = read_trajectory(tmp_path / "trajectory.txt", "tum")
    assert len(stamps) == N and np.all(np.isfinite(poses))
    written = [json.loads(line) for line in (tmp_path / "frames.jsonl").read_text().splitlines()]
    revised = [line for line in written if line.get("revised")]
    assert len(written) == N + 1 and [line["index"] for line in revised] == [5]  # re-placed once 6 tracked
    assert revised[0]["bridged"]
    lines = {line["index"]: line for line in written}  # the last line of a frame holds
    assert sorted(lines) == list(range(N))
    assert lines[5]["tracking_lost"] and lines[5]["predicted"] and "pose from tracker" in lines[5]["reason"]
    assert not lines[5]["keyframe"]
    assert not any(line.get("predicted") for i, line in lines.items() if i != 5)
    assert metrics["ate_rmse_m"] is not None and metrics["ate_rmse_m"] < 0.05  # 1 m a frame, predicted well


def test_most_frames_lost_is_degraded(tmp_path, street, cfg):
    lost = set(range(2, N))  # 10 of 12
    result, metrics = run_folder(tmp_path, FaultyTracker(lost=lost), street, cfg)
    assert result.completed  # no error: the run itself went through
    assert metrics["status"] == "degraded" and metrics["n_lost"] == 10 and metrics["n_predicted"] == 10
    assert json.loads((tmp_path / "metrics.json").read_text())["status"] == "degraded"


def test_no_frame_processed_is_degraded(tmp_path, street, cfg):
    result, metrics = run_folder(tmp_path, FaultyTracker(), street, cfg, frames=[])
    assert metrics["status"] == "degraded" and metrics["n_frames"] == 0
    assert (tmp_path / "metrics.json").is_file() and not (tmp_path / "trajectory.txt").exists()


def record(i, lost=False, **diagnostics):
    return FrameRecord(i, 0.1 * i, 0, i == 0, np.eye(4), None, lost, diagnostics)


def test_counts_and_status():
    records = [record(0), record(1, lost=True, model="lost"), record(2, lost=True, predicted=True),
               record(3, model="stationary"), record(4, lost=True)]
    counts = frame_counts(records)
    assert counts == {"n_lost": 3, "n_predicted": 2, "n_stationary": 1}
    assert run_status(RunResult(frames=records), counts) == "degraded"  # 3 of 5 > 0.5
    assert run_status(RunResult(frames=records), counts, max_lost=0.6) == "completed"
    assert run_status(RunResult(frames=records[:4]), frame_counts(records[:4])) == "completed"  # 2 of 4: half
    assert run_status(RunResult(frames=records, error="RuntimeError: boom"), counts) == "failed"
    assert run_status(RunResult(), frame_counts([])) == "degraded"


def test_a_failed_evaluation_keeps_the_metrics(tmp_path, street, cfg):
    """A frame without a finite timestamp cannot be read back from trajectory.txt: evaluate_run raises."""
    frames = [replace(f, timestamp=float("nan")) if f.index == N - 1 else f for f in street]
    result, metrics = run_folder(tmp_path, FaultyTracker(), street, cfg, frames=frames)
    on_disk = json.loads((tmp_path / "metrics.json").read_text())
    assert on_disk == json.loads(json.dumps(metrics))
    assert on_disk["status"] == "completed" and on_disk["n_frames"] == N
    assert on_disk["ate_rmse_m"] is None and on_disk["eval_note"].startswith("trajectory evaluation failed")
    assert "finite numbers" in on_disk["eval_note"]
    assert (tmp_path / "trajectory.txt").is_file() and (tmp_path / "frames.jsonl").is_file()
    assert not list(tmp_path.glob(".*.tmp"))  # written atomically: no temporary file left behind


def test_degenerate_ground_truth_is_a_note_not_an_error(tmp_path, street, cfg):
    """All ground-truth poses on one point: no Sim(3) alignment exists, the ATE is None and says why."""
    components = Components(tracker=FaultyTracker())
    result = Pipeline(components).run(street)
    result.frames = [replace(r, gt_pose=np.eye(4)) for r in result.frames]
    metrics = write_run(tmp_path, result, street, components, [], cfg)
    assert metrics["status"] == "completed" and metrics["ate_rmse_m"] is None
    assert "cannot align" in metrics["eval_note"]
    assert (tmp_path / "trajectory.png").is_file()


def test_the_maps_own_figures_are_apart_from_the_evaluation(tmp_path, street, cfg):
    """A map's last training step reports a PSNR on its window; with the image evaluation off that
    must not read as the run's PSNR."""
    components = Components(tracker=FaultyTracker())
    result = Pipeline(components).run(street)
    result.map_stats.append({"keyframe": 3, "psnr": 31.5, "loss": 0.02, "n_anchors": 900})
    metrics = write_run(tmp_path, result, street, components, [], cfg)
    assert metrics["psnr"] is None and metrics["image_metrics_note"] == "eval.image_metrics=false"
    assert metrics["map"] == {"psnr": 31.5, "loss": 0.02, "n_anchors": 900}
