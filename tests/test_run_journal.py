"""The run journal: every pose on disk as it is computed, rebuilt exactly after any ending."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from giga.backend.sim3 import Sim3Backend
from giga.callbacks.base import Callback
from giga.callbacks.journal import JournalCallback
from giga.cli.eval import main as giga_eval
from giga.data.synthetic import SyntheticStreet
from giga.errors import ConfigError
from giga.eval.journal import FRAMES, read_journal
from giga.eval.run_camera import read_intrinsics
from giga.eval.run_folder import METRICS, TRAJECTORY, claim_run_dir, fresh_run_dir, is_running, run_dir_problem
from giga.geometry import make_pose, se3_exp
from giga.loop.gt_proximity import GroundTruthProximity
from giga.pipeline import Components, Pipeline
from giga.tracker.ground_truth import GroundTruthTracker


class DriftingTracker(GroundTruthTracker):
    """Ground truth with a growing heading error and lost frames ``lost``: a drift that a loop corrects."""

    def __init__(self, lost=()):
        super().__init__(min_translation_m=2.5, min_rotation_deg=10.0, max_interval=10)
        self.lost = set(lost)

    def track(self, frame, depth, context):
        result = super().track(frame, depth, context)
        drift = se3_exp(np.array([0.0, 0.0, 0.0, 0.0, 2e-4 * frame.index, 0.0]))
        result = replace(result, pose=result.pose @ drift)
        if frame.index in self.lost:
            return replace(result, tracking_lost=True, is_keyframe=False, diagnostics={"model": "lost"})
        return result


@pytest.fixture(scope="module")
def street():
    return SyntheticStreet(n_frames=150, width=64, height=24)


@pytest.fixture(scope="module")
def corrected_run(street, tmp_path_factory):
    """A run whose loop closure moved every keyframe, with lost frames re-placed once tracking returned."""
    folder = tmp_path_factory.mktemp("run")
    components = Components(tracker=DriftingTracker(lost={40, 41, 42}), loop=GroundTruthProximity(),
                            backend=Sim3Backend())
    result = Pipeline(components, [JournalCallback(folder, street.intrinsics)]).run(street)
    assert result.completed and result.loops, "the street's lap must close a loop for this test"
    return folder, result


def test_the_journal_rebuilds_every_pose_after_loop_corrections(corrected_run):
    folder, result = corrected_run
    journal = read_journal(folder)
    assert (folder / "keyframe_updates.jsonl").read_text().strip()  # the corrections were written as they came
    np.testing.assert_array_equal(journal.timestamps, result.timestamps())
    np.testing.assert_array_equal(journal.keyframe_mask, result.keyframe_mask())
    assert np.abs(journal.poses - result.poses()).max() < 1e-12
    np.testing.assert_array_equal(journal.gt, result.gt_poses())
    # the corrections matter: without them the journal's poses would be the drifted ones
    lines = [json.loads(line) for line in (folder / FRAMES).read_text().splitlines()]
    assert sum(bool(line.get("revised")) for line in lines) == 3  # frames 40-42, bridged
    assert read_intrinsics(folder) == SyntheticStreet(n_frames=150, width=64, height=24).intrinsics


def test_a_torn_last_line_is_left_out(corrected_run, tmp_path):
    folder, result = corrected_run
    for name in (FRAMES, "keyframe_updates.jsonl"):
        (tmp_path / name).write_text((folder / name).read_text())
    text = (tmp_path / FRAMES).read_text()
    (tmp_path / FRAMES).write_text(text[: len(text) - 40])  # killed in the middle of the last line
    journal = read_journal(tmp_path)
    assert len(journal.poses) == len(result.frames) - 1


def test_giga_eval_scores_a_killed_run_from_its_journal(corrected_run, tmp_path, capsys):
    folder, result = corrected_run
    for name in (FRAMES, "keyframe_updates.jsonl"):
        (tmp_path / name).write_text((folder / name).read_text())
    (tmp_path / METRICS).write_text(json.dumps({"status": "running", "pid": 1}))  # as a kill -9 leaves it
    assert giga_eval([str(tmp_path)]) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert metrics["status"] == "interrupted" and metrics["n_frames"] == len(result.frames)
    assert metrics["ate_frames"] == len(result.frames) and metrics["ate_rmse_m"] < 0.5
    assert (tmp_path / TRAJECTORY).is_file()


def test_a_run_folder_has_one_run(tmp_path):
    claim = claim_run_dir(tmp_path)
    assert is_running(tmp_path) and json.loads((tmp_path / METRICS).read_text())["status"] == "running"
    with pytest.raises(ConfigError, match="in use by another giga run"):
        claim_run_dir(tmp_path)
    claim.release()
    assert not is_running(tmp_path)
    with pytest.raises(ConfigError, match=r"already holds a run \(metrics.json\)"):
        claim_run_dir(tmp_path)
    assert "already holds a run" in run_dir_problem(tmp_path)
    assert run_dir_problem(tmp_path / "new") is None
    assert run_dir_problem(tmp_path, resuming=True) is None  # resume= continues the run that is there
    claim_run_dir(tmp_path, resuming=True).release()


def test_runs_started_in_the_same_second_get_folders_of_their_own(tmp_path):
    base = str(tmp_path / "outputs" / "2026-12-18" / "09-04-48")
    assert [fresh_run_dir(base) for _ in range(3)] == [base, f"{base}-1", f"{base}-2"]


class FailsAt(Callback):
    def __init__(self, at):
        self.at, self.seen = at, 0

    def on_frame(self, result, record):
        if record.index == self.at:
            raise OSError(28, "No space left on device")
        self.seen += 1


def test_a_failing_callback_is_switched_off_and_the_run_goes_on(street):
    failing, counting = FailsAt(5), FailsAt(-1)
    tracker = GroundTruthTracker(min_translation_m=2.5)
    result = Pipeline(Components(tracker=tracker), [failing, counting]).run(list(street)[:20])
    assert result.completed and len(result.frames) == 20 and counting.seen == 20 and failing.seen == 5
    assert len(result.callback_errors) == 1 and "No space left on device" in result.callback_errors[0]


def test_poses_are_written_exactly(tmp_path):
    """JSON keeps every bit of a float64: the journal is as exact as the run."""
    pose = make_pose(np.eye(3), [np.pi, 1e-17, 1 / 3])
    line = json.loads(json.dumps({"p": [float(v) for v in pose[:3].reshape(12)]}))
    assert np.array_equal(np.array(line["p"]).reshape(3, 4), pose[:3])


class StopsAtKeyframe(Sim3Backend):
    """Ctrl-C (or SIGTERM, raised the same way) during a keyframe's work, after its frame is kept."""

    def add_keyframe(self, keyframe):
        if keyframe.id == 3:
            raise KeyboardInterrupt
        super().add_keyframe(keyframe)


def test_a_stop_during_a_keyframes_work_still_journals_that_frame(street, tmp_path):
    components = Components(tracker=GroundTruthTracker(min_translation_m=2.5), backend=StopsAtKeyframe())
    result = Pipeline(components, [JournalCallback(tmp_path, street.intrinsics)]).run(street)
    assert result.interrupted and result.frames[-1].is_keyframe and result.frames[-1].keyframe_id == 3
    journal = read_journal(tmp_path)
    assert len(journal.poses) == len(result.frames)
    np.testing.assert_array_equal(journal.poses, result.poses())
