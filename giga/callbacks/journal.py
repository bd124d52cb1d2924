"""The run journal: what a run has computed, on disk as it is computed.

``frames.jsonl`` gets one line per processed frame, flushed at once: its reference keyframe and
pose relative to it (``ref_T_cam``), a keyframe's own pose (``world_T_cam``), the true pose where the
dataset has one (``gt_T_cam``), the image it came from (``source``), the tracking state and the
tracker's diagnostics. A frame re-placed later (a lost frame, once tracking returned) is written
again with ``"revised": true``: the last line of a frame is the one that holds. Every pose update
of the backend (loop closures) is appended to ``keyframe_updates.jsonl`` with ``after_frame``, the
number of frame lines written before it. Poses are 12 numbers, the top three rows of the 4x4
matrix, row by row, written exactly (JSON keeps every digit of a float64).

From these two files ``giga.eval.journal`` rebuilds every frame's world pose, following the
keyframe corrections, so a run killed at frame 3000 (``kill -9``, the OOM killer) still has the
trajectory of frames 0-2999. ``intrinsics.json`` is written at the start, and again whenever a
keyframe's camera differs (intrinsics estimated by the depth model). A resumed run starts the
journal again from its checkpoint: one line per frame computed before it, with the keyframe poses
as they were then, and no updates.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from giga.callbacks.base import Callback
from giga.eval.journal import FRAMES, KEYFRAME_UPDATES, pose_row
from giga.eval.run_camera import write_intrinsics
from giga.types import Intrinsics


def _jsonable(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


class JournalCallback(Callback):
    """Writes ``frames.jsonl``, ``keyframe_updates.jsonl`` and ``intrinsics.json`` into ``run_dir``."""

    def __init__(self, run_dir: str | Path, intrinsics: Intrinsics | None = None):
        self.run_dir = Path(run_dir)
        self.intrinsics = intrinsics
        self._frames = self._updates = None
        self._lines = 0
        self._journaled = 0  # records of result.frames written (revisions aside)

    def on_run_start(self, result) -> None:
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self._frames = (self.run_dir / FRAMES).open("w")
        self._updates = (self.run_dir / KEYFRAME_UPDATES).open("w")
        if self.intrinsics is not None:
            write_intrinsics(self.run_dir, self.intrinsics)
        self._catch_up(result)  # a resumed run's frames, up to its checkpoint

    def on_frame(self, result, record) -> None:
        self._catch_up(result)

    def _catch_up(self, result) -> None:
        """Write the records not written yet: normally the newest one; at the run's end also one
        kept just before a stop (SIGTERM, an error) arrived in its keyframe work, before its event."""
        for record in result.frames[self._journaled:]:
            self._write_frame(result, record)
            self._journaled += 1

    def on_frames_revised(self, result, records) -> None:
        for record in records:
            self._write_frame(result, record, revised=True)

    def on_keyframe(self, result, keyframe) -> None:
        if keyframe.frame.intrinsics != self.intrinsics:
            self.intrinsics = keyframe.frame.intrinsics
            write_intrinsics(self.run_dir, self.intrinsics)

    def on_pose_updates(self, result, updates) -> None:
        line = {"after_frame": self._lines, "keyframe_ids": [int(i) for i in updates.keyframe_ids],
                "world_T_cam": [pose_row(p) for p in updates.new_poses]}
        self._updates.write(json.dumps(line) + "\n")
        self._updates.flush()

    def _write_frame(self, result, record, revised: bool = False) -> None:
        line = {
            "index": record.index,
            "timestamp": record.timestamp,
            "source": record.source,
            "keyframe": record.is_keyframe,
            "keyframe_id": record.keyframe_id,
            "tracking_lost": record.tracking_lost,
            "ref_T_cam": pose_row(record.ref_T_cam),
        }
        if record.is_keyframe:
            line["world_T_cam"] = pose_row(result.keyframes.pose(record.keyframe_id))
        if record.gt_pose is not None:
            line["gt_T_cam"] = pose_row(record.gt_pose)
        if revised:
            line["revised"] = True
        # The record's fields win: a tracker's own ``keyframe`` / ``tracking_lost`` diagnostics are its
        # proposal, which the pipeline may overrule (the first frame, a predicted pose).
        line.update({k: _jsonable(v) for k, v in record.diagnostics.items() if k not in line})
        self._frames.write(json.dumps(line) + "\n")
        self._frames.flush()
        self._lines += 1

    def on_run_end(self, result) -> None:
        try:
            self._catch_up(result)
        finally:
            self.close()

    def close(self) -> None:
        files, self._frames, self._updates = (self._frames, self._updates), None, None
        for f in files:
            if f is None:
                continue
            try:
                f.close()
            except OSError:  # the failed write was reported when it happened (the pipeline's callback_errors)
                pass
