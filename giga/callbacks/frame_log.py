"""``frames.jsonl``: one line per processed frame, written as the run goes.

Written and flushed frame by frame so that a run that dies at frame 3000 still leaves the
tracker's diagnostics for frames 0-2999.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from giga.callbacks.base import Callback


def _jsonable(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


class FrameLogCallback(Callback):
    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._file = None

    def on_run_start(self, result) -> None:
        self._file = self.path.open("w")

    def on_frame(self, result, record) -> None:
        line = {
            "index": record.index,
            "timestamp": record.timestamp,
            "keyframe": record.is_keyframe,
            "keyframe_id": record.keyframe_id,
            "tracking_lost": record.tracking_lost,
        }
        # The record's fields win: a tracker's own ``keyframe`` / ``tracking_lost`` diagnostics are its
        # proposal, which the pipeline may overrule (the first frame, a predicted pose).
        line.update({k: _jsonable(v) for k, v in record.diagnostics.items() if k not in line})
        self._file.write(json.dumps(line) + "\n")
        self._file.flush()

    def on_run_end(self, result) -> None:
        self.close()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
